"""The running API: cbdsl.load_policy and cbdsl.run, their settings, the Run and its summary."""

from __future__ import annotations

import csv
import itertools
import re
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel

import cbdsl
from cbdsl.report.log import Event, RunLog, TickRecord
from cbdsl.running import RunSettings, summarize
from cbdsl.running.summary import RunSummary
from cbdsl.sim.protocol import ObjectPose

ROOT = Path(__file__).resolve().parents[1]
GRIPPER = "robot pioneer2_edubot\nworld experiment2\nmain = G^<Gripper>φ(open) → M^<Manip>φ\n"


def test_the_api_doc_runs_as_written(monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "docs/api.md", "exec"), {})


def _fields(model: type[BaseModel]) -> set[str]:
    """Every field name of a model and the models it nests."""
    names = set()
    for name, info in model.model_fields.items():
        names.add(name)
        for arg in [info.annotation, *getattr(info.annotation, "__args__", ())]:
            for inner in [arg, *getattr(arg, "__args__", ())]:
                if isinstance(inner, type) and issubclass(inner, BaseModel):
                    names |= _fields(inner)
    return names


def test_run_files_doc_describes_every_summary_field() -> None:
    doc = (ROOT / "docs" / "run-files.md").read_text(encoding="utf-8")
    missing = sorted(n for n in _fields(RunSummary) if f"`{n}`" not in doc)
    assert not missing, f"docs/run-files.md does not describe {missing}"
    assert {"count", "deadline_misses", "release", "retry", "links"} <= _fields(RunSummary)


@pytest.mark.parametrize(
    ("setting", "value", "words"),
    [
        ("max_time", float("inf"), "(0, 86400] s"),
        ("max_time", 1e308, "(0, 86400] s"),
        ("max_time", -1.0, "(0, 86400] s"),
        ("max_time", 0.0, "(0, 86400] s"),
        ("max_time", float("nan"), "(0, 86400] s"),
        ("period", 0.0, "[0.001, 1] s"),
        ("period", float("nan"), "[0.001, 1] s"),
        ("period", 5.0, "[0.001, 1] s"),
        ("period", 1e-9, "[0.001, 1] s"),
        ("seed", -1, "a whole number ≥ 0"),
        ("seed", 1.5, "a whole number ≥ 0"),
    ],
)
def test_settings_out_of_range_are_refused_with_the_range(setting, value, words) -> None:
    with pytest.raises(cbdsl.UsageError) as info:
        RunSettings(**{setting: value})
    assert f"{setting} must be" in str(info.value) and words in str(info.value)
    # the API refuses them too, before loading anything
    with pytest.raises(cbdsl.UsageError):
        cbdsl.run("no/such/policy.cb", **{setting: value})


def test_settings_refuse_unknown_backends_and_faults() -> None:
    with pytest.raises(cbdsl.UsageError, match="unknown backend 'bullet'"):
        RunSettings(backend="bullet")
    with pytest.raises(cbdsl.UsageError, match="PerturbationSpec"):
        RunSettings(faults={"noise": 1})
    assert RunSettings(max_time=86400, period=1e-3, seed=0).max_time == 86400.0


def test_load_policy_takes_text_or_a_file_and_reports_errors() -> None:
    loaded = cbdsl.load_policy(GRIPPER)
    assert loaded.file is None and loaded.name == "<text>" and loaded.load_s > 0
    assert [s.label for s in loaded.bound.steps] == ["G^<Gripper>φ(open)", "M^<Manip>φ"]
    on_file = cbdsl.load_policy(ROOT / "policies" / "experiment1.cb", world="experiment1_obstacle")
    assert on_file.bound.world == "experiment1_obstacle"
    assert on_file.file.endswith("experiment1.cb")
    with pytest.raises(cbdsl.CbdslIOError, match="no such file"):
        cbdsl.load_policy("no/such/policy.cb")
    with pytest.raises(cbdsl.CheckError, match="unknown resource 'Arm'"):
        cbdsl.load_policy("robot pioneer2_edubot\nworld open\nmain = G^<Arm>φ(open)\n")
    with pytest.raises(cbdsl.UsageError, match="unknown subject-to mode"):
        cbdsl.load_policy(GRIPPER, mode="sideways")
    with pytest.raises(cbdsl.UsageError, match="when a policy is loaded"):
        cbdsl.run(loaded, world="open")


def test_a_run_streams_its_files_and_its_trajectory_matches_them(tmp_path) -> None:
    """At 2 s simulated, the first second of rows is already on disk; the CSV is the arrays."""
    seen: dict[str, int] = {}

    class Peek:
        def on_tick(self, tick: TickRecord) -> None:
            if tick.time >= 2.0 and "rows" not in seen:
                text = (tmp_path / "run" / "trajectory.csv").read_text(encoding="utf-8")
                seen["rows"] = len(text.splitlines()) - 1

        def on_event(self, event: Event) -> None:
            return None

    run = cbdsl.run(
        GRIPPER,
        backend="kinematic",
        max_time=20.0,
        seed=3,
        out=tmp_path / "run",
        listeners=[Peek()],
    )
    assert run.outcome == "converged"
    assert seen["rows"] >= 20  # ≥ 1 s of 0.05 s ticks were flushed while the run went on
    rows = list(csv.DictReader((tmp_path / "run" / "trajectory.csv").open(encoding="utf-8")))
    traj = run.trajectory
    assert list(rows[0]) == list(traj)
    assert len(rows) == run.summary.ticks.count == len(traj["time"])
    for column in ("time", "x", "opening", "cmd_theta1", "obj_cup_x", "wall_s"):
        np.testing.assert_allclose([float(r[column]) for r in rows], traj[column], rtol=1e-8)
    assert traj["obj_cup_held"].dtype == bool and not traj["obj_cup_held"].any()
    assert np.isnan(traj["potential[M^<Manip>φ]"][0])  # M is not active in step 1
    assert run.summary.objects["cup"].position[:2] == [3.0, 7.5]
    steps = run.summary.steps
    assert [(s.index, s.outcome, s.retry) for s in steps] == [
        (0, "converged", 0),
        (1, "converged", 0),
    ]
    assert steps[0].end_s == steps[1].start_s and steps[1].end_s == run.summary.sim_time_s


def test_steps_record_each_activation_and_the_retries_of_its_link() -> None:
    text = (
        "robot pioneer2_edubot\nworld experiment2\noption retries = 2\n"
        "main = M^<Manip>φ ⇌ G^<Gripper>φ(close)\n"
    )
    run = cbdsl.run(text, backend="kinematic", max_time=60.0)
    assert run.outcome == "failed"
    got = [(s.index, s.outcome, s.retry) for s in run.summary.steps]
    assert got == [
        (0, "converged", 0),
        (1, "failed", 0),
        (0, "converged", 0),
        (1, "failed", 1),
        (0, "converged", 0),
        (1, "failed", 2),
    ]
    assert all("closed on nothing" in s.reason for s in run.summary.steps if s.index == 1)
    times = [(s.start_s, s.end_s) for s in run.summary.steps]
    assert all(a <= b for a, b in times) and all(
        b == c for (_, b), (c, _) in itertools.pairwise(times)
    )


def _log_with_a_carried_cup() -> RunLog:
    """Four ticks: the cup held at (1, 2, 0.3), released in the third, resting at z = 0.05."""
    log = RunLog(coordinates=("x",))
    for k, (pos, held, wall) in enumerate(
        [
            ((1.0, 2.0, 0.3), True, 0.01),
            ((1.1, 2.0, 0.3), True, 0.02),
            ((1.1, 2.0, 0.05), False, 0.07),
            ((1.1, 2.03, 0.05), False, 0.03),
        ]
    ):
        log.add_tick(
            TickRecord(
                time=0.05 * k,
                step=0,
                q=np.array([0.0]),
                command=np.array([0.0]),
                scale=1.0,
                members=(),
                wall_s=wall,
                objects=(ObjectPose("cup", pos, held),),
            )
        )
    log.add_event(Event(0.02, "grasp", step=0, data={"subject": "cup"}))
    log.add_event(Event(0.12, "release", step=0, detail="opened", data={"subject": "cup"}))
    log.add_event(Event(0.13, "contact_begin", step=0, data={"subject": "crate"}))
    log.add_event(Event(0.14, "arm_collision_begin", step=0, detail="link3", data={"subject": "t"}))
    log.outcome, log.sim_time = "converged", 0.2
    return log


def test_the_summary_tells_where_an_object_was_released_and_where_it_ended() -> None:
    s = summarize(_log_with_a_carried_cup(), None, RunSettings(period=0.05))
    cup = s.objects["cup"]
    assert cup.release.time_s == 0.12 and cup.release.position == [1.1, 2.0, 0.3]
    assert cup.position == [1.1, 2.03, 0.05] and not cup.held and cup.grasps == 1
    assert cup.final_from_release_xy_m == pytest.approx(0.03)
    assert cup.final_from_release_m == pytest.approx(np.hypot(0.03, 0.25))
    assert s.ticks.count == 4 and s.ticks.deadline_misses == 1 and s.ticks.wall_max_s == 0.07
    assert s.ticks.wall_median_s == pytest.approx(0.025)
    assert s.contacts.base.obstacles == ["crate"] and s.contacts.arm.links == ["link3"]
    assert s.events == {"grasp": 1, "release": 1, "contact_begin": 1, "arm_collision_begin": 1}
    assert s.to_json()["objects"]["cup"]["release"]["step"] == 0


def test_import_cbdsl_is_light_and_the_api_loads_on_use() -> None:
    import subprocess
    import sys

    probe = (
        "import sys, cbdsl\n"
        "heavy = {'pinocchio', 'numba', 'pymunk', 'matplotlib', 'rich'}\n"
        "before = sorted({m.split('.')[0] for m in sys.modules} & heavy)\n"
        "assert callable(cbdsl.run) and callable(cbdsl.load_policy) and 'run' in dir(cbdsl)\n"
        "print(before, sorted({m.split('.')[0] for m in sys.modules} & heavy))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, check=True
    )
    assert out.stdout.strip() == "[] []"


def test_checking_and_binding_read_the_robot_file_once(monkeypatch) -> None:
    """bind() binds the context its checks built: one description load for all the checks."""
    import cbdsl.robot.builder  # noqa: F401 (building the model keeps its own reference)
    import cbdsl.robot.description as description
    from cbdsl.binding.binder import bind_file

    loads: list[str] = []
    real = description.load_description

    def counting(path):
        loads.append(str(path))
        return real(path)

    monkeypatch.setattr(description, "load_description", counting)
    bound = bind_file(ROOT / "policies" / "experiment2.cb")  # main and three definitions
    assert bound.robot == "pioneer2_edubot"
    assert len(loads) == 1 and loads[0].endswith("pioneer2_edubot.toml")
