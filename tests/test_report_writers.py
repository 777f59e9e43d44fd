"""Run logs write to CSV/JSONL/JSON files that read back to the same figures."""

from __future__ import annotations

import csv
import json

import numpy as np

from cbdsl.report import Event, MemberRecord, RunLog, TickRecord, summary, write_run


def sample_log() -> RunLog:
    log = RunLog(coordinates=("x", "y", "theta"))
    for k in range(3):
        members = (MemberRecord("H^<Base>φ(B)", 1.0 - 0.1 * k, "running", 0.5),)
        if k == 2:
            members += (MemberRecord("M^<Base,Manip>φ", -0.02, "converged", 0.0),)
        log.ticks.append(
            TickRecord(
                time=0.05 * k,
                step=0,
                q=np.array([k, 2.0 * k, 0.1]),
                command=np.array([0.5, 0.0, 0.0]),
                scale=1.0,
                members=members,
                ee=np.array([0.1, 0.2, 0.3]) if k else None,
            )
        )
    log.events.append(
        Event(0.1, "retry", step=1, detail="closed on nothing", data={"n": np.int64(2)})
    )
    log.outcome, log.reason = "converged", None
    return log


def test_files_round_trip(tmp_path) -> None:
    log = sample_log()
    traj, events, summ = write_run(log, tmp_path / "run", extra={"final_error_m": 0.001})
    rows = list(csv.DictReader(traj.open(encoding="utf-8")))
    assert len(rows) == 3
    assert float(rows[2]["y"]) == 4.0 and rows[0]["ee_x"] == "" and float(rows[1]["ee_z"]) == 0.3
    assert (
        rows[0]["potential[M^<Base,Manip>φ]"] == ""
        and float(rows[2]["potential[M^<Base,Manip>φ]"]) == -0.02
    )
    (ev,) = [json.loads(line) for line in events.read_text(encoding="utf-8").splitlines()]
    assert ev == {"time": 0.1, "kind": "retry", "step": 1, "detail": "closed on nothing", "n": 2}
    s = json.loads(summ.read_text(encoding="utf-8"))
    assert s["outcome"] == "converged" and s["ticks"] == 3 and s["events"] == {"retry": 1}
    assert s["final_error_m"] == 0.001 and s["duration_s"] == 0.1


def test_histories_have_one_row_per_tick() -> None:
    log = sample_log()
    assert log.q_history().shape == (3, 3)
    ee = log.ee_history()
    assert np.isnan(ee[0]).all() and np.array_equal(ee[1], [0.1, 0.2, 0.3])
    assert summary(RunLog(coordinates=()))["duration_s"] == 0.0
    assert [e.kind for e in log.events_of("retry")] == ["retry"]


def _tick(time: float, cup=(1.0, 2.0, 0.05), held=False) -> TickRecord:
    from cbdsl.sim.protocol import ObjectPose

    return TickRecord(
        time=time,
        step=0,
        q=np.array([time, 0.0, 0.0]),
        command=np.zeros(3),
        scale=1.0,
        members=(MemberRecord("H^<Base>φ(B)", 1.0, "running", 0.0),),
        wall_s=0.002,
        objects=(ObjectPose("cup", cup, held),),
    )


def test_the_trajectory_has_each_objects_pose_and_each_ticks_wall_time(tmp_path) -> None:
    log = RunLog(coordinates=("x", "y", "theta"))
    log.add_tick(_tick(0.0, held=True))
    log.add_tick(_tick(0.05, cup=(1.5, 2.0, 0.3)))
    traj, _, _ = write_run(log, tmp_path)
    rows = list(csv.DictReader(traj.open(encoding="utf-8")))
    assert [r["obj_cup_held"] for r in rows] == ["1", "0"]
    assert [float(r["obj_cup_x"]) for r in rows] == [1.0, 1.5] and rows[1]["obj_cup_z"] == "0.3"
    assert float(rows[0]["wall_s"]) == 0.002


def test_run_files_stream_and_flush_every_simulated_second(tmp_path) -> None:
    from cbdsl.report.writers import RunFiles

    files = RunFiles(tmp_path, ("x", "y", "theta"), ["H^<Base>φ(B)"], ["cup"])

    def on_disk() -> int:
        return len((tmp_path / "trajectory.csv").read_text(encoding="utf-8").splitlines())

    assert on_disk() == 1  # the header, at once
    files.on_tick(_tick(0.0))
    files.on_event(Event(0.0, "start", step=0))
    assert on_disk() == 2
    for k in range(1, 20):
        files.on_tick(_tick(0.05 * k))
    assert on_disk() == 2  # less than a simulated second since the last flush
    files.on_tick(_tick(1.0))
    assert on_disk() == 22
    assert json.loads((tmp_path / "events.jsonl").read_text())["kind"] == "start"
    files.on_tick(_tick(1.05))
    files.close()
    files.close()
    assert on_disk() == 23


def test_final_files_are_replaced_atomically(tmp_path) -> None:
    import os

    import pytest

    from cbdsl.report.writers import atomic_path, write_json

    target = tmp_path / "summary.json"
    write_json({"outcome": "converged"}, target)
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text('{"outc')  # cut short
        raise RuntimeError
    assert json.loads(target.read_text()) == {"outcome": "converged"}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
