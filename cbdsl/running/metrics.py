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
    from cbdsl.report.series import hand_errors as error_series

    out: dict[str, dict[str, float]] = {}
    if not log.ticks:
        return out
    for h in error_series(bound, log):
        d = h.error[np.isfinite(h.error)]
        reached = np.flatnonzero(d <= h.tolerance)
        held = d[reached[0] :] if len(reached) else d
        out[h.controller] = {
            "hand_error_max_after_reaching_m": float(held.max()),
            "hand_error_median_after_reaching_m": float(np.median(held)),
            "share_within_tolerance_after_reaching": float(np.mean(held <= h.tolerance)),
        }
    return out
