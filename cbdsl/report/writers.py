"""Writing a :class:`~cbdsl.report.log.RunLog` to files.

``trajectory.csv``: one row per tick — time [s], active step, the measured
control coordinates, the command [units/s], the saturation scale, the
end-effector position [m], and each member's potential (columns named after
the controllers' labels; empty where a controller was not active).
``events.jsonl``: one JSON object per event. ``summary.json``: outcome, reason,
duration, tick and event counts, and whatever figures the caller adds.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cbdsl.errors import CbdslIOError
from cbdsl.report.log import RunLog

__all__ = [
    "subject_to_summary",
    "summary",
    "write_events",
    "write_run",
    "write_summary",
    "write_trajectory",
]


def _open(path: Path):
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return path.open("w", encoding="utf-8", newline="")
    except OSError as exc:
        raise CbdslIOError(f"cannot write {path}: {exc}") from None


def write_trajectory(log: RunLog, path: Path) -> None:
    labels: list[str] = []
    for t in log.ticks:
        for m in t.members:
            if m.label not in labels:
                labels.append(m.label)
    header = ["time", "step", *log.coordinates, *(f"cmd_{c}" for c in log.coordinates)]
    header += ["scale", "ee_x", "ee_y", "ee_z", *(f"potential[{label}]" for label in labels)]
    with _open(path) as f:
        w = csv.writer(f)
        w.writerow(header)
        for t in log.ticks:
            pots = {m.label: m.potential for m in t.members}
            ee = list(t.ee) if t.ee is not None else ["", "", ""]
            w.writerow(
                [
                    f"{t.time:.6f}",
                    t.step,
                    *(f"{v:.9g}" for v in t.q),
                    *(f"{v:.9g}" for v in t.command),
                    f"{t.scale:.6g}",
                    *(f"{v:.9g}" if v != "" else "" for v in ee),
                    *(f"{pots[label]:.9g}" if label in pots else "" for label in labels),
                ]
            )


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def write_events(log: RunLog, path: Path) -> None:
    with _open(path) as f:
        for e in log.events:
            record = {"time": round(e.time, 6), "kind": e.kind, "step": e.step, "detail": e.detail}
            record.update({k: _jsonable(v) for k, v in e.data.items()})
            f.write(json.dumps(record, ensure_ascii=False) + "\n")


def summary(log: RunLog, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Outcome, reason, simulated duration [s], counts of ticks and of each event kind."""
    kinds: dict[str, int] = {}
    for e in log.events:
        kinds[e.kind] = kinds.get(e.kind, 0) + 1
    out: dict[str, Any] = {
        "outcome": log.outcome,
        "reason": log.reason,
        "duration_s": log.ticks[-1].time if log.ticks else 0.0,
        "ticks": len(log.ticks),
        "events": kinds,
        "subject_to": subject_to_summary(log),
    }
    out.update({k: _jsonable(v) for k, v in (extra or {}).items()})
    return out


def subject_to_summary(log: RunLog) -> dict[str, Any]:
    """The run-time monitor's findings: how many ◁ violations, and the worst one."""
    found = log.events_of("subject_to_violation")
    out: dict[str, Any] = {"violations": len(found), "worst": None}
    if found:
        worst = max(found, key=lambda e: e.data["excess"])
        out["worst"] = {"time_s": worst.time, **worst.data}
    return out


def write_summary(log: RunLog, path: Path, extra: Mapping[str, Any] | None = None) -> None:
    with _open(path) as f:
        json.dump(summary(log, extra), f, indent=2, ensure_ascii=False)
        f.write("\n")


def write_run(log: RunLog, folder: Path, extra: Mapping[str, Any] | None = None) -> list[Path]:
    """All three files into ``folder``; returns their paths."""
    paths = [folder / "trajectory.csv", folder / "events.jsonl", folder / "summary.json"]
    write_trajectory(log, paths[0])
    write_events(log, paths[1])
    write_summary(log, paths[2], extra)
    return paths
