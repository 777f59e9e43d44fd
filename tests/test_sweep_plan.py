"""A sweep's plan: the cross product of robots, worlds, modes and seeds, checked before any run."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

from cbdsl.errors import CbdslError, UsageError
from cbdsl.sweep.plan import POLICY_MODE, label_of, plan_sweep
from cbdsl.sweep.spec import PerturbSpec

OPEN = "robot pioneer2_edubot\nworld open\nmain = G^<Gripper>φ(open)\n"


@pytest.fixture
def policy(tmp_path: Path) -> Path:
    path = tmp_path / "open.cb"
    path.write_text(OPEN, encoding="utf-8")
    return path


def test_the_plan_is_the_cross_product(policy: Path, tmp_path: Path) -> None:
    robots, worlds, modes = (
        ["pioneer2_edubot", "so100_rover"],
        ["open", "experiment1"],
        [
            "projection",
            "search",
        ],
    )
    plan = plan_sweep(
        policy, seeds=3, robots=robots, worlds=worlds, modes=modes, out=tmp_path / "out"
    )
    got = {(t.robot, t.world, t.mode, t.seed) for t in plan.tasks}
    assert got == set(itertools.product(robots, worlds, modes, range(3)))
    assert len(plan.tasks) == 2 * 2 * 2 * 3
    assert [t.id for t in plan.tasks] == sorted(t.id for t in plan.tasks)
    assert "so100_rover.open.search.s0002" in {t.id for t in plan.tasks}


def test_without_options_the_plan_runs_the_policys_own_header(policy: Path, tmp_path: Path) -> None:
    plan = plan_sweep(policy, seeds=2, first_seed=7, out=tmp_path / "out")
    assert [t.id for t in plan.tasks] == [
        "pioneer2_edubot.open.policy.s0007",
        "pioneer2_edubot.open.policy.s0008",
    ]
    t = plan.tasks[0]
    assert (t.robot_arg, t.world_arg, t.mode_arg, t.mode) == (None, None, None, POLICY_MODE)
    assert t.policy_text == OPEN and t.draw_key == ("pioneer2_edubot", "open")


def test_a_task_carries_the_policy_text_and_settings(policy: Path, tmp_path: Path) -> None:
    spec = PerturbSpec.model_validate({"shove": [{"time": 1.0, "impulse": 1.0}]})
    plan = plan_sweep(
        policy, seeds=1, spec=spec, backend="kinematic", max_time=5.0, period=0.1, out=tmp_path
    )
    (t,) = plan.tasks
    assert (t.spec, t.backend, t.max_time, t.period, t.out) == (
        spec,
        "kinematic",
        5.0,
        0.1,
        str(tmp_path),
    )
    assert plan.identity["spec"] == spec.model_dump(mode="json")
    assert plan.identity["max_time_s"] == 5.0


def test_the_identity_follows_the_policy_and_spec(policy: Path, tmp_path: Path) -> None:
    a = plan_sweep(policy, seeds=1, out=tmp_path).identity
    assert plan_sweep(policy, seeds=5, out=tmp_path).identity == a  # more seeds: the same sweep
    other = PerturbSpec.model_validate({"noise": {"base_xy": 0.001}})
    assert plan_sweep(policy, seeds=1, spec=other, out=tmp_path).identity != a
    policy.write_text(OPEN.replace("open)", "close)"), encoding="utf-8")
    assert plan_sweep(policy, seeds=1, out=tmp_path).identity["policy_sha256"] != a["policy_sha256"]


def test_labels_are_names_or_file_stems() -> None:
    assert label_of("tiago") == "tiago"
    assert label_of("robots/my arm.toml") == "my_arm"
    assert label_of("worlds/kitchen.toml") == "kitchen"


def test_two_files_with_one_stem_would_clash(policy: Path, tmp_path: Path) -> None:
    from cbdsl.paths import data_dir

    world = data_dir("policies") / "worlds" / "open.toml"
    copy = tmp_path / "elsewhere" / "open.toml"
    copy.parent.mkdir()
    copy.write_text(world.read_text(encoding="utf-8"), encoding="utf-8")
    with pytest.raises(UsageError, match="same name"):
        plan_sweep(policy, seeds=1, worlds=[str(world), str(copy)], out=tmp_path / "out")


def test_an_unknown_robot_is_refused_before_any_run(policy: Path, tmp_path: Path) -> None:
    with pytest.raises(CbdslError) as info:
        plan_sweep(policy, seeds=1, robots=["hal9000"], out=tmp_path / "out")
    assert "pioneer2_edubot" in info.value.render()  # the choices
    assert not (tmp_path / "out").exists()


def test_a_policy_that_fails_its_checks_is_reported_at_its_place(tmp_path: Path) -> None:
    bad = tmp_path / "bad.cb"
    bad.write_text("robot pioneer2_edubot\nworld open\nmain = G^<Gripper>φ(ajar)\n")
    with pytest.raises(CbdslError) as info:
        plan_sweep(bad, seeds=1, out=tmp_path / "out")
    assert "bad.cb:3:" in info.value.render()


def test_a_world_file_named_relative_to_the_policy_binds_in_the_worker(tmp_path: Path) -> None:
    from cbdsl.paths import data_dir
    from cbdsl.sweep.worker import execute

    here = tmp_path / "lab"
    here.mkdir()
    world = (data_dir("policies") / "worlds" / "open.toml").read_text(encoding="utf-8")
    (here / "mine.toml").write_text(world, encoding="utf-8")
    policy = here / "p.cb"
    policy.write_text('robot pioneer2_edubot\nworld "mine.toml"\nmain = G^<Gripper>φ(open)\n')
    plan = plan_sweep(policy, seeds=1, max_time=2.0, out=tmp_path / "out")
    (task,) = plan.tasks
    assert task.id == "pioneer2_edubot.mine.policy.s0000"
    (tmp_path / "out" / "runs").mkdir(parents=True)
    row = execute(task)
    assert row["outcome"] == "converged", row.get("reason")
