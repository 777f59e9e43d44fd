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
