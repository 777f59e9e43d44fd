"""Running a planned sweep: claim its folder, skip what is done, run the rest, write the results.

:func:`run_sweep` owns ``DIR``: a new sweep needs it new or empty; with
``resume`` it must hold a sweep of the same policy, perturbations and settings
(``DIR/plan.json``), and every run whose folder is complete is kept, not run
again. Each finished row rewrites ``DIR/sweep.csv`` (atomically), so an
interruption — SIGINT or SIGTERM, which end the engine's workers — loses only
the runs in flight; :class:`SweepInterrupted` then says how many are done.
At the end (and at an interruption) ``sweep.json``, ``sweep.png`` and
``index.html`` are written from every complete row.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cbdsl.errors import CbdslIOError, UsageError
from cbdsl.sweep.plan import SweepPlan
from cbdsl.sweep.table import read_row, write_csv
from cbdsl.sweep.worker import TEMP_PREFIX

__all__ = [
    "CSV_FILE",
    "HTML_FILE",
    "JSON_FILE",
    "PLAN_FILE",
    "PLOT_FILE",
    "SweepInterrupted",
    "SweepResult",
    "completed_rows",
    "run_sweep",
]

PLAN_FILE = "plan.json"
CSV_FILE = "sweep.csv"
JSON_FILE = "sweep.json"
PLOT_FILE = "sweep.png"
HTML_FILE = "index.html"


@dataclass(frozen=True)
class SweepResult:
    """What a sweep left: every complete row (sorted by id), and its aggregates."""

    out: Path
    rows: list[dict[str, Any]]
    stats: dict[str, Any]
    ran: int
    """Runs executed in this session (the rest were complete already)."""


class SweepInterrupted(KeyboardInterrupt):
    """A sweep cut short: ``done`` of ``planned`` runs are complete and kept."""

    def __init__(self, signum: int | None, done: int, planned: int) -> None:
        super().__init__(f"{done} of {planned} runs done")
        self.signum, self.done, self.planned = signum, done, planned

    @property
    def exit_code(self) -> int:
        return 128 + (self.signum or 2)


def _claim(out: Path, plan: SweepPlan, resume: bool) -> None:
    from cbdsl.report.writers import write_json

    plan_file = out / PLAN_FILE
    if resume:
        import json

        try:
            identity = json.loads(plan_file.read_text(encoding="utf-8"))["identity"]
        except (OSError, ValueError, KeyError, TypeError):
            raise CbdslIOError(
                f"--resume: {out} holds no sweep ({PLAN_FILE} is missing or unreadable)"
            ) from None
        if identity != plan.identity:
            changed = sorted(k for k in plan.identity if identity.get(k) != plan.identity[k])
            raise UsageError(
                f"--resume: {out} holds another sweep (its {', '.join(changed)} differ)",
                hint="resume with the policy, perturbations and settings it was started with",
            )
    elif out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CbdslIOError(
            f"--out: {out} is not empty; a sweep owns its folder",
            hint="choose a new folder, or add --resume to continue the sweep in it",
        )
    try:
        (out / "runs").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CbdslIOError(f"--out: cannot write in {out}: {exc.strerror or exc}") from None
    write_json({"identity": plan.identity, "runs": [t.id for t in plan.tasks]}, plan_file)


def completed_rows(out: Path, plan: SweepPlan) -> dict[str, dict[str, Any]]:
    """The rows of the plan's runs whose folders are complete; stale temporary folders go."""
    runs = out / "runs"
    for stale in runs.glob(f"{TEMP_PREFIX}*"):
        with contextlib.suppress(OSError):
            shutil.rmtree(stale)
    done = {}
    for task in plan.tasks:
        row = read_row(runs / task.id)
        if row is not None and row.get("id") == task.id:
            done[task.id] = row
    return done


def _write_results(out: Path, plan: SweepPlan, rows: dict[str, dict[str, Any]]) -> dict:
    from cbdsl.report.writers import write_json
    from cbdsl.sweep.aggregate import aggregate

    spec = plan.tasks[0].spec if plan.tasks else None
    ordered = [rows[k] for k in sorted(rows)]
    if spec is not None:
        write_csv(out / CSV_FILE, ordered, spec)
    meta = {
        "policy": plan.tasks[0].policy_name if plan.tasks else None,
        "perturbations": spec.description if spec is not None else "",
        "identity": plan.identity,
    }
    stats = aggregate(ordered, planned=len(plan.tasks), meta=meta)
    write_json(stats, out / JSON_FILE)
    return stats


def _write_figures(out: Path, plan: SweepPlan, rows: list[dict[str, Any]], stats: dict) -> None:
    from cbdsl.sweep.overview import write_overview
    from cbdsl.sweep.plot import plot_sweep

    if not plan.tasks or not rows:
        return
    plot = plot_sweep(rows, plan.tasks[0].spec, out / PLOT_FILE)
    write_overview(
        out / HTML_FILE, rows, stats, plan.tasks[0].spec, plot=plot.name if plot else None
    )


def _raise_pending() -> None:
    """Raise the signal noted while ``sweep.csv`` was being written, if one was."""
    from cbdsl.running.interrupt import RunInterrupted, pending

    signum = pending()
    if signum is not None:
        raise RunInterrupted(signum)


def run_sweep(
    plan: SweepPlan,
    out: str | Path,
    engine_factory: Callable[[], Any],
    *,
    resume: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    on_start: Callable[[int, int, int], None] | None = None,
) -> SweepResult:
    """Run ``plan``'s runs not yet complete in ``out`` on the engine ``engine_factory`` makes.

    ``on_start(total, done, successes)`` is called once the complete runs are
    known, ``on_row(row)`` after every finished run. A ``KeyboardInterrupt``
    stops the engine, writes the results so far and raises :class:`SweepInterrupted`.
    """
    from cbdsl.running.interrupt import deferred

    out = Path(out)
    _claim(out, plan, resume)
    rows = completed_rows(out, plan)
    todo = [t for t in plan.tasks if t.id not in rows]
    if on_start is not None:
        on_start(len(plan.tasks), len(rows), sum(1 for r in rows.values() if r.get("success")))
    ran = 0
    engine = None
    try:
        if todo:
            engine = engine_factory()
            for row in engine.rows(todo):
                rows[row["id"]] = row
                ran += 1
                with deferred():
                    write_csv(out / CSV_FILE, [rows[k] for k in sorted(rows)], plan.tasks[0].spec)
                _raise_pending()
                if on_row is not None:
                    on_row(row)
            engine.close()
            engine = None
    except KeyboardInterrupt as exc:
        with deferred():
            if engine is not None:
                with contextlib.suppress(Exception):
                    engine.stop()
                engine = None
            # what the stopped workers left half-written goes; what they finished stays
            rows.update(completed_rows(out, plan))
            _write_results(out, plan, rows)
        raise SweepInterrupted(getattr(exc, "signum", None), len(rows), len(plan.tasks)) from None
    finally:
        if engine is not None:  # another error: end the workers before it propagates
            with contextlib.suppress(Exception):
                engine.stop()
    with deferred():
        stats = _write_results(out, plan, rows)
        ordered = [rows[k] for k in sorted(rows)]
        _write_figures(out, plan, ordered, stats)
    return SweepResult(out=out, rows=ordered, stats=stats, ran=ran)
