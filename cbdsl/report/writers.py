"""Writing a :class:`~cbdsl.report.log.RunLog` to files (``docs/run-files.md``).

``trajectory.csv``: one row per tick — time [s], active step, the measured
control coordinates, the command [units/s], the saturation scale, the
end-effector position [m], the tick's wall time [s], each object's pose
(``obj_NAME_x``, ``_y``, ``_z`` [m], ``_held`` 0/1) and each member's
potential (columns named after the controllers' labels; empty where a
controller was not active). ``events.jsonl``: one JSON object per event.
``summary.json``: whatever summary the caller gives.

:class:`RunFiles` writes the first two *while* a run goes (it is a
:class:`~cbdsl.report.log.RunListener`), flushed at least every simulated
second, so an interrupted run keeps what it did. Final files (the summary,
figures) are written atomically: to a temporary file beside the target, then
``os.replace``d, so a reader never sees half a file.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from cbdsl.errors import CbdslIOError
from cbdsl.report.log import Event, RunLog, TickRecord

__all__ = [
    "RunFiles",
    "atomic_path",
    "event_record",
    "subject_to_summary",
    "summary",
    "trajectory_header",
    "trajectory_row",
    "write_events",
    "write_json",
    "write_run",
    "write_summary",
    "write_trajectory",
]

_UMASK = os.umask(0)
os.umask(_UMASK)

#: The files a run writes into its folder.
TRAJECTORY, EVENTS, SUMMARY = "trajectory.csv", "events.jsonl", "summary.json"


def _open(path: Path) -> IO[str]:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return path.open("w", encoding="utf-8", newline="")
    except OSError as exc:
        raise CbdslIOError(f"cannot write {path}: {exc.strerror or exc}") from None


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) that becomes ``path`` on success.

    On an exception the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_UMASK)  # as an ordinary open() would have made it
    except OSError as exc:
        raise CbdslIOError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise CbdslIOError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def write_json(data: Any, path: str | Path) -> Path:
    """``data`` as indented JSON (UTF-8), written atomically."""
    path = Path(path)
    text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------ rows


def trajectory_header(
    coordinates: Sequence[str], labels: Sequence[str], objects: Sequence[str]
) -> list[str]:
    """The trajectory's column names (also the keys of ``Run.trajectory``)."""
    header = ["time", "step", *coordinates, *(f"cmd_{c}" for c in coordinates)]
    header += ["scale", "ee_x", "ee_y", "ee_z", "wall_s"]
    for name in objects:
        header += [f"obj_{name}_x", f"obj_{name}_y", f"obj_{name}_z", f"obj_{name}_held"]
    return header + [f"potential[{label}]" for label in labels]


def trajectory_row(t: TickRecord, labels: Sequence[str], objects: Sequence[str]) -> list[str]:
    """One tick as CSV cells, in :func:`trajectory_header`'s order (empty where unknown)."""
    pots = {m.label: m.potential for m in t.members}
    ee = [f"{v:.9g}" for v in t.ee] if t.ee is not None else ["", "", ""]
    poses = {o.name: o for o in t.objects}
    cells = [
        f"{t.time:.6f}",
        str(t.step),
        *(f"{v:.9g}" for v in t.q),
        *(f"{v:.9g}" for v in t.command),
        f"{t.scale:.6g}",
        *ee,
        f"{t.wall_s:.9g}",
    ]
    for name in objects:
        o = poses.get(name)
        cells += [f"{v:.9g}" for v in o.position] + [str(int(o.held))] if o else [""] * 4
    return cells + [f"{pots[label]:.9g}" if label in pots else "" for label in labels]


def _labels(log: RunLog) -> list[str]:
    labels: list[str] = []
    for t in log.ticks:
        for m in t.members:
            if m.label not in labels:
                labels.append(m.label)
    return labels


def _objects(log: RunLog) -> list[str]:
    return [o.name for o in log.ticks[0].objects] if log.ticks else []


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def event_record(e: Event) -> dict[str, Any]:
    """An event as its ``events.jsonl`` object."""
    record = {"time": round(e.time, 6), "kind": e.kind, "step": e.step, "detail": e.detail}
    record.update({k: _jsonable(v) for k, v in e.data.items()})
    return record


# ------------------------------------------------------------------ whole logs


def write_trajectory(log: RunLog, path: Path) -> None:
    labels, objects = _labels(log), _objects(log)
    with atomic_path(path) as tmp, _open(tmp) as f:
        w = csv.writer(f)
        w.writerow(trajectory_header(log.coordinates, labels, objects))
        for t in log.ticks:
            w.writerow(trajectory_row(t, labels, objects))


def write_events(log: RunLog, path: Path) -> None:
    with atomic_path(path) as tmp, _open(tmp) as f:
        for e in log.events:
            f.write(json.dumps(event_record(e), ensure_ascii=False) + "\n")


def summary(log: RunLog, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A log's bare summary: outcome, reason, simulated duration [s], tick and event counts.

    A run's full summary (``summary.json``) is :class:`cbdsl.running.RunSummary`.
    """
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
    write_json(summary(log, extra), path)


def write_run(
    log: RunLog, folder: Path, extra: Mapping[str, Any] | None = None, *, record=None
) -> list[Path]:
    """All three files into ``folder``; returns their paths.

    ``record`` is the summary to write (a mapping); by default :func:`summary`
    of the log with ``extra``.
    """
    folder = Path(folder)
    paths = [folder / TRAJECTORY, folder / EVENTS, folder / SUMMARY]
    write_trajectory(log, paths[0])
    write_events(log, paths[1])
    write_json(dict(record) if record is not None else summary(log, extra), paths[2])
    return paths


# ------------------------------------------------------------------ streaming


class RunFiles:
    """``trajectory.csv`` and ``events.jsonl`` in ``folder``, written as a run records them.

    The columns are fixed when the files open: ``labels`` are every controller
    label the run can show, ``objects`` the world's object names. Both files
    are flushed whenever ``flush_every`` simulated seconds [s] have passed since
    the last flush, and on :meth:`close`.
    """

    def __init__(
        self,
        folder: str | Path,
        coordinates: Sequence[str],
        labels: Sequence[str],
        objects: Sequence[str],
        *,
        flush_every: float = 1.0,
    ) -> None:
        self.folder = Path(folder)
        self.labels, self.objects = list(labels), list(objects)
        self.flush_every = flush_every
        self._csv_file = _open(self.folder / TRAJECTORY)
        self._events = _open(self.folder / EVENTS)
        self._csv = csv.writer(self._csv_file)
        self._csv.writerow(trajectory_header(coordinates, self.labels, self.objects))
        self._flushed_at = -math.inf
        self.flush()

    def on_tick(self, tick: TickRecord) -> None:
        self._csv.writerow(trajectory_row(tick, self.labels, self.objects))
        if tick.time - self._flushed_at >= self.flush_every:
            self._flushed_at = tick.time
            self.flush()

    def on_event(self, event: Event) -> None:
        self._events.write(json.dumps(event_record(event), ensure_ascii=False) + "\n")

    def flush(self) -> None:
        try:
            self._csv_file.flush()
            self._events.flush()
        except OSError as exc:
            raise CbdslIOError(f"cannot write {self.folder}: {exc.strerror or exc}") from None

    def close(self) -> None:
        """Flush and close both files (again: a no-op)."""
        for f in (self._csv_file, self._events):
            if not f.closed:
                f.flush()
                f.close()

    @property
    def paths(self) -> list[Path]:
        return [self.folder / TRAJECTORY, self.folder / EVENTS]
