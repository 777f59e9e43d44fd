"""Figures of merit of a run, per controller: how well each arm controller held its target.

For every harmonic arm controller with a Cartesian target (a point, line,
box or sphere; not a posture), over the ticks of the steps it belongs to:
the hand's distance from the target after it first came within tolerance.
Metric names carry their unit (``_m``), as in ``summary.json``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cbdsl.binding.bound import BoundPolicy
    from cbdsl.report.log import RunLog

__all__ = ["hand_errors"]


def hand_errors(bound: BoundPolicy, log: RunLog) -> dict[str, dict[str, float]]:
    """Controller label → ``hand_error_max_after_reaching_m``, ``…_median_…`` and the share.

    ``share_within_tolerance_after_reaching`` is the fraction (0–1) of those
    ticks with the hand within the target's tolerance.
    """
    from cbdsl.controllers.harmonic import HarmonicController
    from cbdsl.controllers.harmonic_maps import ArmCSpace
    from cbdsl.cspace.distance import goal_distance
    from cbdsl.world.targets import PostureTarget

    out: dict[str, dict[str, float]] = {}
    if not log.ticks:
        return out
    ee = log.ee_history()
    steps = np.array([t.step for t in log.ticks])
    known = np.isfinite(ee).all(axis=1)
    for i, step in enumerate(bound.steps):
        for c in step.controllers:
            inner = getattr(c, "inner", c)
            if not isinstance(inner, HarmonicController) or not isinstance(inner.cspace, ArmCSpace):
                continue
            target = inner.cspace.target
            if target is None or isinstance(target, PostureTarget):
                continue
            rows = (steps == i) & known
            if not rows.any():
                continue
            d, _ = goal_distance(target, ee[rows])
            tol = inner.cspace.tolerance
            reached = np.flatnonzero(d <= tol)
            held = d[reached[0] :] if len(reached) else d
            out[inner.label] = {
                "hand_error_max_after_reaching_m": float(held.max()),
                "hand_error_median_after_reaching_m": float(np.median(held)),
                "share_within_tolerance_after_reaching": float(np.mean(held <= tol)),
            }
    return out
