"""One run of a sweep, as a worker does it: bind, draw the faults, run, measure, write.

:func:`execute` is what every engine calls, in whatever process: its result
(the run's row) depends on the task alone. A worker process keeps one binding
cache per robot and world (:func:`cbdsl.running.load_policy`'s ``cache``), so
the arm's lookup tables, the base's map and the arm's workspace are built once
per worker; the controllers themselves are bound afresh for every run, so no
run sees what an earlier one left in them.

The run's files go into a hidden temporary folder under ``runs/``, which is
renamed to ``runs/<id>/`` once complete, its ``row.json`` written last: a
folder named for a run is always a complete run.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import secrets
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cbdsl.errors import CbdslError
from cbdsl.sweep.draw import DrawContext, DrawnFaults, draw_faults
from cbdsl.sweep.plan import RunTask
from cbdsl.sweep.table import ROW_FILE

if TYPE_CHECKING:
    from cbdsl.binding.bound import BoundPolicy
    from cbdsl.report.series import HandError
    from cbdsl.running import Run

__all__ = [
    "FAULTS_FILE",
    "TEMP_PREFIX",
    "binding_caches",
    "execute",
    "knock_recovery",
    "run_folder",
]

#: The file in each run's folder with the faults it drew.
FAULTS_FILE = "faults.json"
#: How a run's folder is named while it is being written.
TEMP_PREFIX = ".tmp-"

_CACHES: dict[tuple[str | None, str | None], dict] = {}


def binding_caches() -> dict[tuple[str | None, str | None], dict]:
    """This process's binding caches, by (robot, world) as the tasks give them."""
    return _CACHES


def run_folder(out: str | Path, run_id: str) -> Path:
    return Path(out) / "runs" / run_id


def _context(bound: BoundPolicy) -> DrawContext:
    robot, world = bound.robot_model, bound.world_model
    joints = tuple(robot.manip.coordinates) if robot.find_resource("Manip") is not None else ()
    objects = {name: (float(o.at[0]), float(o.at[1])) for name, o in world.objects.items()}
    return DrawContext(joints=joints, objects=objects)


def _jittered(bound: BoundPolicy, offset: tuple[float, float, float]) -> BoundPolicy:
    """``bound`` with its world's start pose moved by ``offset`` (dx, dy [m], dθ [rad])."""
    if not any(offset):
        return bound
    world = bound.world_model
    s = world.start
    start = s.model_copy(
        update={
            "base": (s.base[0] + offset[0], s.base[1] + offset[1]),
            "heading_deg": s.heading_deg + math.degrees(offset[2]),
        }
    )
    return dataclasses.replace(bound, world_model=world.model_copy(update={"start": start}))


def knock_recovery(
    times: np.ndarray, series: Sequence[HandError], knocks: Sequence[float], period: float
) -> tuple[int, int, float | None]:
    """(knocks that struck a held Cartesian goal, those the hand came back from, slowest [s]).

    ``times`` [s] are the ticks', ``series`` the hand errors (NaN outside their
    step) and ``knocks`` the knocks' times [s]. A knock at t strikes a held goal
    when that goal's step is running at t and the hand was within tolerance at
    some tick of the step before t. The hand is back at the first later tick of
    the same step within tolerance; a knock that leaves the hand within
    tolerance, or that it leaves only more than 1 s later, is recovered in 0 s.
    A knock the hand never comes back from in its step counts as struck, not
    recovered.
    """
    hit = back = 0
    slowest: float | None = None
    for t in knocks:
        for h in series:
            finite = np.isfinite(h.error)
            at = np.flatnonzero((times >= t) & finite)
            if not len(at) or times[at[0]] - t > period * 1.5:
                continue  # the goal's step was not running at the knock
            k = at[0]
            first = k
            while first > 0 and finite[first - 1]:
                first -= 1
            last = k
            while last + 1 < len(finite) and finite[last + 1]:
                last += 1
            if not np.any(h.error[first:k] <= h.tolerance):
                continue  # not yet reached: the knock struck no held goal
            hit += 1
            err = h.error[k : last + 1]
            out = np.flatnonzero(err > h.tolerance)
            if not len(out) or times[k + out[0]] - t > 1.0:
                recovery = 0.0
            else:
                inside = np.flatnonzero(err[out[0] :] <= h.tolerance)
                if not len(inside):
                    continue  # never back within tolerance in this step
                recovery = float(times[k + out[0] + inside[0]] - t)
            back += 1
            slowest = recovery if slowest is None else max(slowest, recovery)
    return hit, back, None if slowest is None else round(slowest, 6)


def _knock_recovery(run: Run, faults: DrawnFaults) -> tuple[int, int, float | None]:
    from cbdsl.report.series import hand_errors
    from cbdsl.world.perturbations import JointDisplacement

    knocks = [e.time for e in faults.perturbations.events if isinstance(e, JointDisplacement)]
    if not knocks or run.bound is None or not run.log.ticks:
        return 0, 0, None
    times = run.log.times().astype(float)
    return knock_recovery(times, hand_errors(run.bound, run.log), knocks, run.settings.period)


def _delivered(task: RunTask, run: Run) -> tuple[bool | None, float | None]:
    """Whether the spec's object ended, not held, within its radius of the target; how far."""
    from cbdsl.cspace.distance import goal_distance

    want = task.spec.success
    if want.object is None or run.bound is None:
        return None, None
    obj = run.summary.objects.get(want.object)
    if obj is None:
        return False, None
    target = run.bound.world_model.target(want.near)
    p = np.asarray(obj.position, dtype=float)
    if hasattr(target, "base"):
        d = float(np.hypot(*(p[:2] - np.asarray(target.base, dtype=float))))
    else:
        centre = np.asarray(p, dtype=float).copy()
        lo, hi = target.bounds
        centre[2] = float(np.clip(centre[2], lo[2], hi[2]))  # horizontal distance only
        dist, _ = goal_distance(target, centre[None, :])
        d = float(dist[0])
    ok = not obj.held and d <= want.radius
    return ok, round(d, 6)


def _hand_error(run: Run) -> float | None:
    values = [
        m["hand_error_max_after_reaching_m"]
        for m in run.summary.metrics.values()
        if "hand_error_max_after_reaching_m" in m
    ]
    return round(max(values), 6) if values else None


def _row(task: RunTask, run: Run, faults: DrawnFaults) -> dict[str, Any]:
    s = run.summary
    hit, back, slowest = _knock_recovery(run, faults)
    delivered, off = _delivered(task, run)
    want = task.spec.success
    success = s.outcome == "converged" and delivered is not False
    if want.max_arm_contacts is not None:
        success = success and s.contacts.arm.count <= want.max_arm_contacts
    if want.max_base_contacts is not None:
        success = success and s.contacts.base.count <= want.max_base_contacts
    return {
        **_identity(task),
        **faults.values,
        "outcome": s.outcome,
        "success": success,
        "reason": s.reason,
        "sim_time_s": s.sim_time_s,
        "converge_time_s": s.sim_time_s if s.outcome == "converged" else None,
        "wall_time_s": round(s.wall_time_s, 3),
        "base_contacts": s.contacts.base.count,
        "arm_contacts": s.contacts.arm.count,
        "subject_to_violations": s.subject_to.violations,
        "hand_error_max_m": _hand_error(run),
        "knocks_hit": hit,
        "knocks_recovered": back,
        "knock_recovery_max_s": slowest,
        "retries": s.events.get("retry", 0),
        "retried_steps": sum(1 for a in s.steps if a.retry),
        "delivered": delivered,
        "object_error_m": off,
    }


def _identity(task: RunTask) -> dict[str, Any]:
    return {
        "id": task.id,
        "seed": task.seed,
        "robot": task.robot,
        "world": task.world,
        "mode": task.mode,
    }


def _error_row(task: RunTask, exc: CbdslError) -> dict[str, Any]:
    """The row of a run whose input was bad; its reason is the error on one line, with choices."""
    lines = [ln.strip() for ln in exc.render().splitlines() if ln.strip()]
    reason = "; ".join(lines).removeprefix("error: ")
    return {**_identity(task), "outcome": "error", "success": False, "reason": reason}


def _finish(tmp: Path, final: Path, row: dict[str, Any]) -> None:
    from cbdsl.report.writers import write_json

    write_json(row, tmp / ROW_FILE)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)


def execute(task: RunTask) -> dict[str, Any]:
    """Run ``task`` into ``out/runs/<id>/`` and return its row (also its ``row.json``).

    A problem with the run's input (a policy that does not bind on this robot, a
    fault naming a joint the arm lacks) is a row with outcome ``error``. A run
    cut short by a signal leaves no folder and raises ``KeyboardInterrupt``.
    """
    from cbdsl.report.writers import write_json
    from cbdsl.running import RunSettings, load_policy, run_bound

    final = run_folder(task.out, task.id)
    tmp = final.parent / f"{TEMP_PREFIX}{task.id}-{secrets.token_hex(4)}"
    tmp.mkdir(parents=True)
    try:
        try:
            cache = _CACHES.setdefault((task.robot_arg, task.world_arg), {})
            loaded = load_policy(
                task.policy_text,
                robot=task.robot_arg,
                world=task.world_arg,
                mode=task.mode_arg,
                cache=cache,
                file=task.policy_name,
            )
            faults = draw_faults(task.spec, task.seed, task.draw_key, _context(loaded.bound))
            write_json(faults.model_dump(mode="json"), tmp / FAULTS_FILE)
            settings = RunSettings(
                backend=task.backend,
                seed=task.seed,
                max_time=task.max_time,
                period=task.period,
                faults=faults.perturbations,
            )
            bound = _jittered(loaded.bound, faults.start_offset)
            run = run_bound(
                bound,
                settings,
                label=task.id,
                policy=task.policy_name,
                out=tmp,
                load_s=loaded.load_s,
            )
        except CbdslError as exc:
            row = _error_row(task, exc)
        else:
            if run.outcome == "interrupted":
                raise KeyboardInterrupt(task.id)
            row = _row(task, run, faults)
            if task.report:
                from cbdsl.report.html import write_report

                entry = (run.label, run.bound, run.log, run.summary.to_json())
                write_report([entry], tmp / "report.html")
        _finish(tmp, final, row)
        return row
    finally:
        with contextlib.suppress(OSError):
            if tmp.exists():
                shutil.rmtree(tmp)
