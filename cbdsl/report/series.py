"""The time series the HTML report plots, computed from a bound policy and its run log.

Each function returns plain arrays over the run's ticks (NaN where a value
does not apply, e.g. a controller's potential while its step is not active):

* :func:`potentials`: each controller's potential φ;
* :func:`hand_errors`: each arm controller's distance [m] from its Cartesian
  target, with the target's tolerance;
* :func:`joint_fractions`: each arm joint's place in its range (0 at the lower
  limit, 1 at the upper), with the angle [rad];
* :func:`base_speed`: the base's measured speed [m/s] between ticks;
* :func:`wall_times`: each tick's wall time [s], when the log recorded it;
* :func:`step_spans`: the stretches of time each step was active.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cbdsl.report.log import RunLog

__all__ = [
    "HandError",
    "JointSeries",
    "StepSpan",
    "base_speed",
    "hand_errors",
    "joint_fractions",
    "potentials",
    "step_spans",
    "wall_times",
]


def potentials(log: RunLog) -> dict[str, np.ndarray]:
    """Controller label → its potential at each tick (NaN while not a member)."""
    n = len(log.ticks)
    out: dict[str, np.ndarray] = {}
    for i, t in enumerate(log.ticks):
        for m in t.members:
            if m.label not in out:
                out[m.label] = np.full(n, np.nan)
            out[m.label][i] = m.potential
    return out


@dataclass(frozen=True)
class HandError:
    """One arm controller's hand error [m] at each tick (NaN outside its step)."""

    label: str
    target: str
    error: np.ndarray
    tolerance: float
    #: the arm controller's own label (``label`` adds its step)
    controller: str = ""


def _target_name(world: Any, target: Any) -> str:
    for name, t in world.targets.items():
        if t is target or t == target:
            return name
    return "target"


def _displacements(log: RunLog, world: Any, name: str) -> np.ndarray:
    """Object ``name``'s displacement [m] from its place in the world file, per tick."""
    origin = np.asarray(world.objects[name].centre, dtype=float)
    out = np.zeros((len(log.ticks), 3))
    for k, tick in enumerate(log.ticks):
        pose = next((o for o in tick.objects if o.name == name), None)
        if pose is not None:
            out[k] = np.asarray(pose.position, dtype=float) - origin
    return out


def hand_errors(bound: Any, log: RunLog) -> list[HandError]:
    """Distance of the hand from each arm controller's Cartesian target, while its step runs."""
    from cbdsl.controllers.harmonic import HarmonicController
    from cbdsl.controllers.harmonic_maps import ArmCSpace
    from cbdsl.cspace.distance import goal_distance
    from cbdsl.world.targets import PostureTarget

    ee = log.ee_history()
    steps = np.array([t.step for t in log.ticks], dtype=int)
    out: list[HandError] = []
    for i, step in enumerate(bound.steps):
        for c in step.controllers:
            inner = getattr(c, "inner", c)
            if not isinstance(inner, HarmonicController) or not isinstance(inner.cspace, ArmCSpace):
                continue
            target = inner.cspace.nominal
            if target is None or isinstance(target, PostureTarget):
                continue
            rows = (steps == i) & np.isfinite(ee).all(axis=1)
            if not rows.any():
                continue
            err = np.full(len(steps), np.nan)
            follows = getattr(target, "follows", None)
            if follows:  # the point moved with its object: each tick's own point
                shift = _displacements(log, bound.world_model, follows)
                points = np.asarray(target.point) + shift[rows]
                err[rows] = np.linalg.norm(ee[rows] - points, axis=1)
            else:
                err[rows], _ = goal_distance(target, ee[rows])
            out.append(
                HandError(
                    label=f"{inner.label} (step {i + 1})",
                    target=_target_name(bound.world_model, target),
                    error=err,
                    tolerance=float(inner.cspace.tolerance),
                    controller=inner.label,
                )
            )
    return out


@dataclass(frozen=True)
class JointSeries:
    """One arm joint over the run: its angle [rad] and its place in its range [0, 1]."""

    name: str
    angle: np.ndarray
    fraction: np.ndarray
    lower: float
    upper: float


def joint_fractions(bound: Any, log: RunLog) -> list[JointSeries]:
    """Each arm joint's angle [rad] and (angle − lower) / (upper − lower), tick by tick."""
    arm = bound.actuation.arm
    if arm is None or not log.ticks:
        return []
    q = log.q_history()
    robot = bound.robot_model
    names = log.coordinates
    out = []
    for k in range(*arm.indices(len(names))):
        lo, hi = float(robot.lower[k]), float(robot.upper[k])
        span = hi - lo if np.isfinite(hi - lo) and hi > lo else np.nan
        out.append(
            JointSeries(
                name=names[k], angle=q[:, k], fraction=(q[:, k] - lo) / span, lower=lo, upper=hi
            )
        )
    return out


def base_speed(bound: Any, log: RunLog) -> np.ndarray | None:
    """The base's measured speed [m/s] at each tick (from the step to the next; 0 at the end)."""
    base = bound.actuation.base
    if base is None or len(log.ticks) < 2:
        return None
    q = log.q_history()
    xy = q[:, base][:, :2]
    dt = np.diff(log.times())
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.linalg.norm(np.diff(xy, axis=0), axis=1) / dt
    return np.append(np.where(dt > 0, v, 0.0), 0.0)


def wall_times(log: RunLog) -> np.ndarray | None:
    """Each tick's wall time [s] (NaN where missing), or ``None`` when no tick recorded one."""
    values = [getattr(t, "wall_s", None) for t in log.ticks]
    if all(v is None for v in values):
        return None
    return np.array([np.nan if v is None else float(v) for v in values])


@dataclass(frozen=True)
class StepSpan:
    """Step ``step`` (0-based) was active from ``start`` to ``end`` [s]."""

    step: int
    label: str
    start: float
    end: float


def step_spans(bound: Any, log: RunLog) -> list[StepSpan]:
    """Contiguous stretches of ticks with the same active step; each ends where the next begins."""
    spans: list[StepSpan] = []
    ticks = log.ticks
    for i, t in enumerate(ticks):
        if spans and spans[-1].step == t.step:
            continue
        if spans:
            last = spans[-1]
            spans[-1] = StepSpan(last.step, last.label, last.start, t.time)
        label = bound.steps[t.step].label if 0 <= t.step < len(bound.steps) else str(t.step)
        end = ticks[i + 1].time if i + 1 < len(ticks) else t.time
        spans.append(StepSpan(t.step, label, t.time, end))
    if spans and ticks:
        last = spans[-1]
        period = ticks[1].time - ticks[0].time if len(ticks) > 1 else 0.0
        spans[-1] = StepSpan(last.step, last.label, last.start, ticks[-1].time + period)
    return spans
