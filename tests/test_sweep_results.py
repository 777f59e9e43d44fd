"""``sweep.csv``'s cells and order, ``sweep.json``'s groups, and the progress line's estimate."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest

from cbdsl.sweep.aggregate import aggregate, group_stats, percentiles, wilson
from cbdsl.sweep.draw import fault_columns
from cbdsl.sweep.progress import SweepProgress, eta_text
from cbdsl.sweep.spec import PerturbSpec
from cbdsl.sweep.table import IDENTITY_COLUMNS, OUTCOME_COLUMNS, columns, csv_text, write_csv

SPEC = PerturbSpec.model_validate(
    {
        "shove": [{"time": [1.0, 2.0], "impulse": [0.0, 4.0]}],
        "knock": [{"time": 1.0, "delta": [-0.3, 0.3]}],
    }
)


def _row(seed: int, *, mode: str = "policy", success: bool = True, **extra) -> dict:
    return {
        "id": f"r.w.{mode}.s{seed:04d}",
        "seed": seed,
        "robot": "r",
        "world": "w",
        "mode": mode,
        "outcome": "converged" if success else "timeout",
        "success": success,
        "sim_time_s": 10.0 + seed,
        "converge_time_s": 10.0 + seed if success else None,
        "wall_time_s": 1.5,
        "base_contacts": 0,
        "arm_contacts": 0,
        "retries": 0,
        **extra,
    }


def test_the_header_is_identity_faults_outcome() -> None:
    header = columns(SPEC)
    assert header == [*IDENTITY_COLUMNS, *fault_columns(SPEC), *OUTCOME_COLUMNS]
    assert "knock1_joint" in header and "shove1_impulse_ns" in header


def test_rows_are_sorted_by_id_and_cells_are_plain() -> None:
    rows = [
        _row(2, shove1_impulse_ns=1.25, knock1_joint="theta2"),
        _row(0, success=False, reason="timeout after 5 s"),
        _row(1, hand_error_max_m=float("nan")),
    ]
    table = list(csv.DictReader(io.StringIO(csv_text(rows, SPEC))))
    assert [r["id"] for r in table] == ["r.w.policy.s0000", "r.w.policy.s0001", "r.w.policy.s0002"]
    assert [r["success"] for r in table] == ["0", "1", "1"]
    assert table[0]["reason"] == "timeout after 5 s" and table[0]["converge_time_s"] == ""
    assert table[1]["hand_error_max_m"] == ""  # NaN: does not apply
    assert table[2]["shove1_impulse_ns"] == "1.25" and table[2]["knock1_joint"] == "theta2"
    assert table[2]["knock1_time_s"] == ""  # not in the row: empty


def test_csv_floats_round_trip_exactly() -> None:
    value = 0.1 + 0.2
    (r,) = csv.DictReader(io.StringIO(csv_text([_row(0, shove1_impulse_ns=value)], SPEC)))
    assert float(r["shove1_impulse_ns"]) == value


def test_write_csv_replaces_the_file_atomically(tmp_path: Path) -> None:
    path = tmp_path / "sweep.csv"
    write_csv(path, [_row(0)], SPEC)
    write_csv(path, [_row(0), _row(1)], SPEC)
    assert len(path.read_text(encoding="utf-8").splitlines()) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv"]


def test_groups_are_robot_world_mode_and_all_pools_them() -> None:
    rows = [_row(s, mode="projection", success=s != 3) for s in range(10)]
    rows += [_row(s, mode="search", success=s % 2 == 0, retries=1) for s in range(4)]
    stats = aggregate(rows, planned=20, meta={"policy": "p.cb"})
    assert stats["policy"] == "p.cb"
    assert (stats["runs_planned"], stats["runs_done"], stats["complete"]) == (20, 14, False)
    proj, search = stats["groups"]
    assert (proj["mode"], proj["runs"], proj["successes"]) == ("projection", 10, 9)
    assert proj["wilson95"] == pytest.approx(wilson(9, 10), abs=1e-6)
    assert (search["runs_with_retries"], search["retried_successes"]) == (4, 2)
    assert stats["all"]["successes"] == 11 and stats["all"]["runs"] == 14
    assert proj["outcomes"] == {"converged": 9, "timeout": 1}


def test_percentiles_skip_what_does_not_apply() -> None:
    assert percentiles([None, float("nan")]) is None
    p = percentiles([1.0, None, 2.0, 3.0, 4.0, 5.0])
    assert (p["p50"], p["max"]) == (3.0, 5.0)
    stats = group_stats([_row(0, success=False), _row(1)])
    assert stats["converge_time_s"]["max"] == 11.0  # only the run that converged
    assert stats["delivered"] is None  # no object to deliver in these runs


def test_delivery_is_counted_where_runs_report_it() -> None:
    rows = [_row(0, delivered=True), _row(1, delivered=False, success=False)]
    assert group_stats(rows)["delivered"] == 1


def test_eta_text() -> None:
    assert eta_text(None) == "…"
    assert eta_text(42.4) == "42 s left"
    assert eta_text(725) == "12 min 5 s left"
    assert eta_text(7300) == "2 h 1 min left"


def test_progress_counts_runs_and_successes_and_estimates_from_this_session() -> None:
    stream = io.StringIO()
    with SweepProgress(10, done=4, successes=3, stream=stream) as bar:
        assert bar.remaining_s() is None  # resumed runs say nothing of the rate
        bar.add({"success": True})
        bar.add({"success": False})
        assert (bar.done, bar.successes) == (6, 4)
        left = bar.remaining_s()
        assert left is not None and left >= 0.0
