"""One run per operator on the thesis robot (Pioneer2 + Edubot), kinematic backend."""

from __future__ import annotations

import numpy as np
import pytest

from cbdsl.binding.binder import bind
from cbdsl.cspace.distance import goal_distance
from cbdsl.scheduler import Scheduler, SchedulerSettings
from cbdsl.sim import KinematicBackend
from cbdsl.sim.adapter import spec_from
from cbdsl.syntax import parse_policy


def _run(main: str, world: str = "experiment1", max_time: float = 8.0, extra: str = ""):
    text = f"robot pioneer2_edubot\nworld {world}\n{extra}main = {main}\n"
    bound = bind(parse_policy(text, file="ops.cb"))
    backend = KinematicBackend(spec_from(bound.robot_model, bound.world_model))
    log = Scheduler(bound, backend, SchedulerSettings(max_time=max_time)).run(seed=0)
    return bound, log


def _line_distance(bound, log) -> np.ndarray:
    d, _ = goal_distance(bound.world_model.target("line"), log.ee_history())
    return d


def test_subject_to_the_base_moves_while_the_hand_holds_its_line() -> None:
    """◁: the base's H is subject to the arm's; hold=ee redirects its steps through the arm."""
    bound, log = _run("H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)")
    d = _line_distance(bound, log)
    reached = int(np.flatnonzero(d <= 0.02)[0])
    assert np.all(d[reached:] <= 0.02 + 1e-9)  # the subordinate never takes the hand off
    q = log.q_history()
    assert q[-1, 0] - q[reached, 0] > 0.5  # and the base still made its way towards B


def test_subject_to_without_the_hold_the_base_waits_for_nothing() -> None:
    """◁ the other way round: the arm subject to the base never slows the base."""
    alone = _run("H^<Base>φ(B)", max_time=4.0)[1]
    _, log = _run("H^<Manip>φ(line) ◁ H^<Base>φ(B)", max_time=4.0)
    a, b = alone.q_history(), log.q_history()
    assert np.allclose(a[:, :3], b[:, :3], atol=1e-9)  # the dominant's own steps, unchanged


def test_concurrent_members_act_in_the_same_ticks() -> None:
    """;: the arm reaches its line while the gripper opens, in the same ticks."""
    bound, log = _run("H^<Manip>φ(line) ; G^<Gripper>φ(open)")
    arm, g = bound.actuation.arm, bound.actuation.gripper
    both = [t for t in log.ticks if np.any(t.command[arm] != 0) and t.command[g] != 0]
    assert both, "no tick commanded both members"
    assert log.ticks[-1].q[g] > 0.04
    assert _line_distance(bound, log)[-1] <= 0.02


def test_sequence_runs_its_steps_in_order() -> None:
    """→: the gripper opens, then the arm reaches; each step acts only in its own ticks."""
    bound, log = _run("G^<Gripper>φ(open) → H^<Manip>φ(line)")
    assert [e.kind for e in log.events if e.kind in ("start", "advance")] == ["start", "advance"]
    g, arm = bound.actuation.gripper, bound.actuation.arm
    for t in log.ticks:
        if t.step == 0:
            assert np.all(t.command[arm] == 0)
        else:
            assert t.command[g] == 0
    assert log.outcome == "converged"


def test_retry_reruns_the_previous_step_when_the_next_fails() -> None:
    """⇌: closing on nothing fails; the arm's step is re-run, once, then the reasons."""
    _, log = _run(
        "H^<Manip>φ(line) ⇌ G^<Gripper>φ(close)", extra="option retries = 1\n", max_time=20.0
    )
    kinds = [e.kind for e in log.events]
    assert kinds.count("retry") == 1
    assert log.outcome == "failed"
    assert log.reason.count("closed on nothing") == 2


@pytest.mark.parametrize("mode", ["projection", "search", "nullspace"])
def test_every_subject_to_mode_holds_the_line(mode: str) -> None:
    bound, log = _run(
        "H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)", extra=f"option subject_to = {mode}\n"
    )
    d = _line_distance(bound, log)
    reached = int(np.flatnonzero(d <= 0.02)[0])
    assert np.all(d[reached:] <= 0.02 + 1e-9)


def test_the_thesis_hierarchy_converges_with_its_concurrent_arm_pair() -> None:
    """``policies/hierarchy.cb``: M^<Manip> runs concurrently with the arm's H, which holds
    the line against it. The pair reaches a steady state the command no longer changes, so
    the composite converges where the base stops, with the hand on the line throughout."""
    from cbdsl.paths import data_dir

    path = data_dir("policies") / "hierarchy.cb"
    bound = bind(parse_policy(path.read_text(encoding="utf-8"), file=str(path)))
    backend = KinematicBackend(spec_from(bound.robot_model, bound.world_model))
    log = Scheduler(bound, backend, SchedulerSettings(max_time=60.0)).run(seed=0)
    assert log.outcome == "converged", log.outcome
    d = _line_distance(bound, log)
    reached = int(np.flatnonzero(d <= 0.02)[0])
    assert np.all(d[reached:] <= 0.02 + 1e-9)
    assert log.q_history()[-1, 0] > 5.0  # the base drove most of the way to B first


@pytest.mark.parametrize("mode", ["projection", "search", "nullspace"])
def test_figure_5_5_the_base_passes_the_block_on_the_lines_side_holding_it(mode: str) -> None:
    """Thesis Figure 5.5 (``policies/experiment1_obstacle.cb``): a low block on the straight
    way. The composed base map takes the base round it between the block and the line, and
    with the drive's acceleration in the composition the hand keeps the line on the way and
    where the base stops, short of B (which no place that holds the line reaches)."""
    bound, log = _run(
        "M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)",
        world="experiment1_obstacle",
        max_time=30.0,
        extra=f"option subject_to = {mode}\n",
    )
    assert log.outcome == "converged", log.outcome
    d = _line_distance(bound, log)
    reached = int(np.flatnonzero(d <= 0.02)[0])
    assert np.mean(d[reached:] <= 0.02 + 1e-9) >= 0.99
    q = log.q_history()
    assert q[-1, 0] > 5.8  # past the block (x 4.6–5.4, base radius 0.26 m)
    past = q[:, 0] > 4.6 - 0.26
    assert np.all(q[past & (q[:, 0] < 5.4 + 0.26), 1] > 3.4)  # north of it, the line's side
    banned = ("subject_to_violation", "contact_begin", "arm_collision_begin")
    assert not [e for e in log.events if e.kind in banned]
