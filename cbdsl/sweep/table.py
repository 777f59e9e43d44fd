"""``sweep.csv``: one row per run, sorted by run id, written atomically.

A row is a plain dict (what a worker returns and what each run's
``row.json`` keeps); :func:`columns` orders its keys: the run's identity,
then the drawn faults (:func:`cbdsl.sweep.draw.fault_columns`), then the
outcome and the figures of merit. Empty cells mean "does not apply" (a fault
that did not happen, a hand error of a policy without a Cartesian arm goal).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from cbdsl.sweep.draw import fault_columns
from cbdsl.sweep.spec import PerturbSpec

__all__ = [
    "IDENTITY_COLUMNS",
    "OUTCOME_COLUMNS",
    "ROW_FILE",
    "WALL_COLUMNS",
    "columns",
    "csv_text",
    "read_row",
    "write_csv",
]

#: The file in each run's folder that holds its row; written last, so it marks a complete run.
ROW_FILE = "row.json"

IDENTITY_COLUMNS = ("id", "seed", "robot", "world", "mode")
OUTCOME_COLUMNS = (
    "outcome",
    "success",
    "reason",
    "sim_time_s",
    "converge_time_s",
    "wall_time_s",
    "base_contacts",
    "arm_contacts",
    "subject_to_violations",
    "hand_error_max_m",
    "knocks_hit",
    "knocks_recovered",
    "knock_recovery_max_s",
    "retries",
    "retried_steps",
    "delivered",
    "object_error_m",
)
#: The columns that measure the machine, not the run (they differ between engines).
WALL_COLUMNS = ("wall_time_s",)


def columns(spec: PerturbSpec) -> list[str]:
    """The header of ``sweep.csv`` for a sweep with ``spec``."""
    return [*IDENTITY_COLUMNS, *fault_columns(spec), *OUTCOME_COLUMNS]


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_text(rows: Iterable[Mapping[str, Any]], spec: PerturbSpec) -> str:
    """The CSV of ``rows`` (sorted by id), with ``spec``'s header."""
    header = columns(spec)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in sorted(rows, key=lambda r: r["id"]):
        writer.writerow([_cell(row.get(c)) for c in header])
    return buf.getvalue()


def write_csv(path: Path, rows: Iterable[Mapping[str, Any]], spec: PerturbSpec) -> Path:
    """Write ``sweep.csv`` atomically (a temporary file renamed over it)."""
    from cbdsl.report.writers import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(csv_text(rows, spec), encoding="utf-8")
    return path


def read_row(folder: Path) -> dict[str, Any] | None:
    """The row of a complete run's folder, or None when it has none (or an unreadable one)."""
    path = folder / ROW_FILE
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
