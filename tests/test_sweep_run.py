"""Small real sweeps: their files, resume, and the same rows on every engine and worker count.

Each sweep runs 4 seeds of a short policy (the arm reaching a point in the
open world, knocked and shoved) for 3 simulated seconds: a few seconds of wall
time. The Dask sweeps run on real ``distributed.LocalCluster`` process workers
on the loopback.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from cbdsl.errors import CbdslIOError, UsageError
from cbdsl.sweep import load_perturb_spec, make_engine, plan_sweep, run_sweep
from cbdsl.sweep.draw import draw_faults
from cbdsl.sweep.plan import SweepPlan
from cbdsl.sweep.table import WALL_COLUMNS
from cbdsl.sweep.worker import FAULTS_FILE, binding_caches, execute

POLICY = "robot pioneer2_edubot\nworld open\nmain = H^<Manip>φ(front)\n"
SPEC = """description = "short: noise, jitter, a knock and a shove"
[noise]
base_xy = [0.0, 0.001]
[start]
x = [-0.01, 0.01]
theta_deg = [-1.0, 1.0]
[[knock]]
time = [1.5, 2.0]
delta = [-0.1, 0.1]
[[shove]]
time = [0.5, 1.5]
impulse = [0.0, 1.0]
"""
SEEDS = 4
MAX_TIME = 3.0


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("sweep_in")
    (d / "reach.cb").write_text(POLICY, encoding="utf-8")
    (d / "short.toml").write_text(SPEC, encoding="utf-8")
    return d / "reach.cb", d / "short.toml"


def _plan(files: tuple[Path, Path], out: Path, seeds: int = SEEDS) -> SweepPlan:
    policy, spec = files
    return plan_sweep(policy, seeds=seeds, spec=load_perturb_spec(spec), max_time=MAX_TIME, out=out)


def _sweep(files, out: Path, engine: str = "local", jobs: int = 1, **kw):
    return run_sweep(_plan(files, out), out, lambda: make_engine(engine, jobs, **kw))


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "sweep.csv").open(encoding="utf-8") as f:
        return [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def one_job(files, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("one") / "sweep"
    _sweep(files, out, jobs=1)
    return out


def test_a_sweep_writes_its_files(one_job: Path) -> None:
    names = {p.name for p in one_job.iterdir()}
    assert names >= {"plan.json", "sweep.csv", "sweep.json", "sweep.png", "index.html", "runs"}
    runs = sorted(p.name for p in (one_job / "runs").iterdir())
    assert runs == [f"pioneer2_edubot.open.policy.s{s:04d}" for s in range(SEEDS)]
    for run in runs:
        have = {p.name for p in (one_job / "runs" / run).iterdir()}
        assert have >= {"summary.json", "events.jsonl", "trajectory.csv", FAULTS_FILE, "row.json"}
    assert (one_job / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_each_row_records_its_drawn_faults_and_outcome(files, one_job: Path) -> None:
    rows = _rows(one_job)
    assert [int(r["seed"]) for r in rows] == list(range(SEEDS))
    spec = load_perturb_spec(files[1])
    for r in rows:
        folder = one_job / "runs" / r["id"]
        faults = json.loads((folder / FAULTS_FILE).read_text(encoding="utf-8"))
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        for column, value in faults["values"].items():
            assert r[column] == ("" if value is None else str(value)), column
        drawn = draw_faults(spec, int(r["seed"]), ("pioneer2_edubot", "open"), _context())
        assert faults["values"] == drawn.values
        assert (
            r["outcome"] == summary["outcome"] and float(r["sim_time_s"]) == summary["sim_time_s"]
        )
        assert int(r["arm_contacts"]) == summary["contacts"]["arm"]["count"]
        assert r["knock1_joint"] and r["shove1_impulse_ns"]
        assert r["hand_error_max_m"] != ""  # the arm holds a Cartesian goal
    assert len({r["knock1_delta_rad"] for r in rows}) == SEEDS


def _context():
    from cbdsl.sweep.draw import DrawContext

    return DrawContext(joints=("theta1", "theta2", "theta3", "theta4", "theta5"))


def test_sweep_json_matches_the_rows(one_job: Path) -> None:
    stats = json.loads((one_job / "sweep.json").read_text(encoding="utf-8"))
    rows = _rows(one_job)
    assert stats["complete"] and stats["runs_done"] == SEEDS == stats["all"]["runs"]
    assert stats["all"]["successes"] == sum(r["success"] == "1" for r in rows)
    (group,) = stats["groups"]
    assert (group["robot"], group["world"], group["mode"]) == ("pioneer2_edubot", "open", "policy")
    low, high = group["wilson95"]
    assert 0.0 <= low <= group["success_rate"] <= high <= 1.0
    assert stats["perturbations"] == "short: noise, jitter, a knock and a shove"


def test_the_overview_links_each_run(one_job: Path) -> None:
    page = (one_job / "index.html").read_text(encoding="utf-8")
    for r in _rows(one_job):
        assert f'href="runs/{r["id"]}/summary.json"' in page  # no reports: the summary
    assert "sweep.png" in page


def test_two_workers_give_the_same_rows(files, one_job: Path, tmp_path: Path) -> None:
    _sweep(files, tmp_path / "two", jobs=2)
    assert _rows(tmp_path / "two") == _rows(one_job)


def test_dask_local_cluster_gives_the_same_rows(files, one_job: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    _sweep(files, tmp_path / "dask", engine="dask", jobs=2)
    assert _rows(tmp_path / "dask") == _rows(one_job)


def test_dask_uses_a_running_scheduler(files, one_job: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        _sweep(files, tmp_path / "remote", engine="dask", scheduler=cluster.scheduler_address)
    assert _rows(tmp_path / "remote") == _rows(one_job)


def test_an_unreachable_scheduler_is_an_io_error() -> None:
    pytest.importorskip("distributed")
    from cbdsl.sweep.engines import DaskEngine

    with pytest.raises(CbdslIOError, match="cannot reach"):
        DaskEngine(1, scheduler="tcp://127.0.0.1:9", timeout=2.0)


class _Counting:
    """An engine that runs tasks in this process and counts them."""

    def __init__(self) -> None:
        self.workers, self.ran = 1, []

    def rows(self, tasks):
        for t in tasks:
            self.ran.append(t.id)
            yield execute(t)

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass


def test_resume_skips_complete_runs(files, one_job: Path, tmp_path: Path) -> None:
    import shutil

    out = tmp_path / "resumed"
    shutil.copytree(one_job, out)
    gone = "pioneer2_edubot.open.policy.s0002"
    shutil.rmtree(out / "runs" / gone)
    (out / "runs" / ".tmp-half-written").mkdir()  # what a killed worker leaves
    engine = _Counting()
    result = run_sweep(_plan(files, out), out, lambda: engine, resume=True)
    assert engine.ran == [gone] and result.ran == 1
    assert _rows(out) == _rows(one_job)
    assert not (out / "runs" / ".tmp-half-written").exists()
    again = _Counting()
    assert run_sweep(_plan(files, out), out, lambda: again, resume=True).ran == 0
    assert again.ran == []
    more = _Counting()  # more seeds: only the new ones run
    run_sweep(_plan(files, out, seeds=SEEDS + 1), out, lambda: more, resume=True)
    assert more.ran == [f"pioneer2_edubot.open.policy.s{SEEDS:04d}"]


def test_resume_refuses_another_sweep(files, one_job: Path, tmp_path: Path) -> None:
    import shutil

    out = tmp_path / "other"
    shutil.copytree(one_job, out)
    plan = plan_sweep(files[0], seeds=SEEDS, max_time=MAX_TIME, out=out)  # no perturbations
    with pytest.raises(UsageError, match="another sweep"):
        run_sweep(plan, out, _Counting, resume=True)


def test_a_new_sweep_will_not_write_into_a_used_folder(files, one_job: Path) -> None:
    with pytest.raises(CbdslIOError, match="not empty"):
        run_sweep(_plan(files, one_job), one_job, _Counting)


def test_a_worker_builds_the_heavy_set_up_once_per_robot_and_world(files, tmp_path: Path) -> None:
    plan = _plan(files, tmp_path)
    (tmp_path / "runs").mkdir()
    binding_caches().clear()
    execute(plan.tasks[0])
    (cache,) = binding_caches().values()
    built = dict(cache)
    assert built  # the arm's lookup tables, at least
    execute(plan.tasks[1])
    assert binding_caches() == {(None, None): cache}
    assert all(cache[k] is v for k, v in built.items())  # reused, not rebuilt


def test_with_reports_the_overview_links_each_runs_report(files, tmp_path: Path) -> None:
    policy, spec = files
    out = tmp_path / "reported"
    plan = plan_sweep(
        policy, seeds=1, spec=load_perturb_spec(spec), max_time=1.0, out=out, report=True
    )
    run_sweep(plan, out, _Counting)
    (task,) = plan.tasks
    assert (out / "runs" / task.id / "report.html").stat().st_size > 0
    page = (out / "index.html").read_text(encoding="utf-8")
    assert f'href="runs/{task.id}/report.html"' in page


def test_a_row_counts_the_runs_retries(tmp_path: Path) -> None:
    """Closing on nothing fails; ⇌ re-runs the opening, up to `option retries` times."""
    policy = tmp_path / "retry.cb"
    policy.write_text(
        "robot pioneer2_edubot\nworld open\noption retries = 2\n"
        "main = G^<Gripper>φ(open) ⇌ G^<Gripper>φ(close)\n",
        encoding="utf-8",
    )
    plan = plan_sweep(policy, seeds=1, max_time=20.0, out=tmp_path / "out")
    (tmp_path / "out" / "runs").mkdir(parents=True)
    row = execute(plan.tasks[0])
    assert (row["outcome"], row["success"]) == ("failed", False)
    assert row["retries"] == 2 and row["retried_steps"] >= 1
    assert "gave up" in row["reason"]


def test_a_fault_naming_a_joint_the_arm_lacks_is_an_error_row(files, tmp_path: Path) -> None:
    from cbdsl.sweep.spec import PerturbSpec

    spec = PerturbSpec.model_validate({"knock": [{"time": 1.0, "joints": ["elbow"], "delta": 0.1}]})
    out = tmp_path / "bad"
    plan = plan_sweep(files[0], seeds=2, spec=spec, max_time=1.0, out=out)
    result = run_sweep(plan, out, _Counting)
    assert [r["outcome"] for r in result.rows] == ["error", "error"]
    reason = result.rows[0]["reason"]
    assert "'elbow'" in reason and "theta2" in reason and "\n" not in reason
    assert result.stats["all"]["successes"] == 0 and result.stats["complete"]
