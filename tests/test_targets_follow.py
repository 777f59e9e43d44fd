"""A hand point that follows an object: validated in the world file, moved by what the
robot senses, re-mapped when it moves, and measured against where the object was."""

from __future__ import annotations

import numpy as np
import pytest

from cbdsl.errors import CbdslError
from cbdsl.world.load import load_world
from cbdsl.world.perturbations import ObjectMove, PerturbationSpec

WORLD = """
[bounds]
x = [0.0, 4.0]
y = [0.0, 4.0]
z = [0.0, 2.0]

[start]
base = [1.0, 1.0]

[objects.cup]
shape = "cylinder"
radius = 0.02
height = 0.1
mass = 0.1
at = [2.0, 2.0, 0.0]

[targets.grasp]
point = [2.0, 2.0, 0.05]
follows = "{name}"
"""


def test_a_point_that_follows_an_unknown_object_is_a_located_error(tmp_path) -> None:
    path = tmp_path / "w.toml"
    path.write_text(WORLD.format(name="mug"), encoding="utf-8")
    with pytest.raises(CbdslError) as info:
        load_world(str(path))
    d = info.value.diagnostics[0]
    assert "follows 'mug', which is not an object of this world; its objects: cup" in d.message
    assert d.span is not None and (d.span.line, d.span.column) == (19, 1)  # its follows key


def _h_of(main: str):
    """The bound policy of ``main = …`` in Experiment 2's world, and its one H."""
    from cbdsl.binding.binder import bind
    from cbdsl.controllers.harmonic import HarmonicController
    from cbdsl.syntax import parse_policy

    text = f"robot pioneer2_edubot\nworld experiment2\nmain = {main}\n"
    bound = bind(parse_policy(text, file="f.cb"))
    (h,) = [c for c in bound.steps[0].controllers if isinstance(c, HarmonicController)]
    return bound, h


def test_the_target_moves_with_the_sensed_object_and_goes_stale() -> None:
    bound, h = _h_of("H^<Manip>φ(grasp)")
    cspace = h.cspace
    q = bound.robot_model.neutral.copy()
    q[:3] = (2.6, 7.5, 0.0)
    cspace.masks(q)
    assert not cspace.stale(q)
    cup = np.asarray(bound.world_model.objects["cup"].centre)
    cspace.sense({"cup": tuple(cup + np.array([0.004, 0.0, 0.0]))})  # within a centimetre: same map
    assert cspace.target.point == pytest.approx((3.004, 7.5, 0.05)) and not cspace.stale(q)
    cspace.sense({"cup": tuple(cup + np.array([0.0, 0.03, 0.0]))})
    assert cspace.target.point == pytest.approx((3.0, 7.53, 0.05)) and cspace.stale(q)
    assert cspace.nominal.point == (3.0, 7.5, 0.05)  # the world file's target is kept
    cspace.masks(q)
    assert not cspace.stale(q)


def _experiment2_with_the_cup_moved(time: float, position: tuple[float, float]):
    """Experiment 2 (kinematic backend) with the cup put down at ``position`` at ``time``."""
    import cbdsl
    from cbdsl.paths import data_dir

    moved = ObjectMove(time=time, object="cup", position=position)
    return cbdsl.run(
        str(data_dir("policies") / "experiment2.cb"),
        backend="kinematic",
        max_time=400.0,
        faults=PerturbationSpec(events=(moved,)),
    )


def test_experiment2_grasps_a_cup_moved_while_the_arm_reaches_for_it() -> None:
    """The cup knocked 4.5 cm aside just after the approach: the hand goes to where it is
    now, the grasp closes on it, and it is delivered."""
    run = _experiment2_with_the_cup_moved(32.0, (3.03, 7.535))
    s = run.summary
    assert s.outcome == "converged", s.reason
    cup = s.objects["cup"]
    assert not cup.held and cup.grasps == 1
    release = np.array([8.5, 7.5])
    assert np.linalg.norm(np.asarray(cup.position[:2]) - release) < 0.1
    grasp = s.metrics["H^<Manip>φ(grasp)"]
    assert grasp["share_within_tolerance_after_reaching"] == 1.0  # against the moved cup


def test_a_base_pose_that_follows_an_unknown_object_is_a_located_error(tmp_path) -> None:
    text = WORLD.format(name="cup") + '\n[targets.beside]\nbase = [1.6, 2.0]\nfollows = "mug"\n'
    path = tmp_path / "w.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CbdslError) as info:
        load_world(str(path))
    d = info.value.diagnostics[0]
    assert "target 'beside' follows 'mug', which is not an object of this world" in d.message
    assert d.span is not None and d.span.line == text.count("\n")  # the follows line


def test_a_base_goal_moves_with_the_sensed_object_and_gets_new_goal_cells() -> None:
    bound, h = _h_of("H^<Base>φ(pickup)")
    cspace = h.cspace
    q = bound.robot_model.neutral.copy()
    _, before = cspace.masks(q)
    before = before.copy()
    cup = np.asarray(bound.world_model.objects["cup"].centre)
    cspace.sense({"cup": tuple(cup + np.array([0.005, 0.0, 0.0]))})  # within a centimetre
    assert not cspace.stale(q)
    cspace.sense({"cup": tuple(cup + np.array([0.4, 0.3, 0.0]))})
    assert cspace.target.base == pytest.approx((3.0, 7.8)) and cspace.stale(q)
    assert cspace.nominal.base == (2.6, 7.5) and cspace.target.heading_deg == 0.0
    _, after = cspace.masks(q)
    assert not cspace.stale(q)
    grid = cspace.grid
    assert after[grid.cell_of(np.array([3.0, 7.8]))] and after.sum() != 0
    assert not (after & before).any()  # the old goal cells are goal cells no longer
    term = cspace.terminal(np.r_[np.array([3.0, 7.8, 0.0]), q[3:]])
    assert np.linalg.norm(term.r) == pytest.approx(0.0, abs=1e-12)


def test_a_base_goal_carried_into_an_obstacle_fails_the_controller() -> None:
    """The cup carried onto the crate: no free cell holds the moved pick-up pose."""
    from cbdsl.controllers.controller import Observation, Status

    bound, h = _h_of("H^<Base>φ(pickup)")
    q = bound.robot_model.neutral.copy()
    q[:3] = (1.5, 1.5, 0.0)
    cup = np.asarray(bound.world_model.objects["cup"].centre)
    moved = cup + np.array([-0.6, -3.4, 0.0])  # the pick-up pose 0.4 m west of it: (2.0, 4.1)
    assert bound.world_model.obstacles["crate"].contains_xy(np.array([2.0, 4.1]))
    ev = h.evaluate(Observation(q=q, time=0.0, objects={"cup": tuple(moved)}))
    assert ev.status is Status.FAILED and "no free cell" in ev.reason


def test_experiment2_retries_the_approach_when_the_cup_is_carried_out_of_reach() -> None:
    """The cup carried 0.36 m off after the approach: the reach stops closing in and
    fails, ⇌ re-runs the approach to the pick-up pose beside where the cup is now, and
    the retried reach grasps it; the cup is delivered."""
    run = _experiment2_with_the_cup_moved(33.5, (3.35, 7.6))  # the approach ends ~30.8 s
    s = run.summary
    assert s.outcome == "converged", s.reason
    retries = [e for e in run.events if e.kind == "retry"]
    assert len(retries) == 1 and "no longer closing in" in retries[0].detail
    cup = s.objects["cup"]
    assert not cup.held and cup.grasps == 1
    assert np.linalg.norm(np.asarray(cup.position[:2]) - np.array([8.5, 7.5])) < 0.1
