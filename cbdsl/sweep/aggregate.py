"""``sweep.json``: success rates with Wilson 95 % intervals, and percentiles, per group of runs.

A group is one (robot, world, mode); ``all`` pools every run. The success
rate's interval is Wilson's score interval (:func:`wilson`), which stays inside
[0, 1] and is honest at 0 or n successes, where the normal approximation is
not. Times are simulated seconds; wall time, which depends on the machine, is
reported apart.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["PERCENTILES", "Z95", "aggregate", "group_stats", "percentiles", "wilson"]

#: The standard normal's 97.5 % quantile: a two-sided 95 % interval.
Z95 = 1.959963984540054
#: The percentiles reported of each figure.
PERCENTILES = (5, 50, 90, 95)


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's score interval for a binomial proportion: ``(low, high)`` in [0, 1].

    With ``n = 0`` nothing is known: ``(0, 1)``.
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 ≤ successes ≤ n, got {successes} of {n}")
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    # exactly, low ≤ p ≤ high, with high = 1 at n successes and low = 0 at none;
    # rounding must not move the bounds across the estimate
    return (max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half)))


def percentiles(values: Iterable[float | None]) -> dict[str, float] | None:
    """``p5``, ``p50``, ``p90``, ``p95`` and ``max`` of the values given (None: none given)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return None
    out = {f"p{q}": round(float(np.percentile(v, q)), 6) for q in PERCENTILES}
    out["max"] = round(float(v.max()), 6)
    return out


def _count(rows: Sequence[Mapping[str, Any]], key: str, value: Any = True) -> int:
    return sum(1 for r in rows if r.get(key) == value)


def group_stats(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The figures of one group of rows."""
    n = len(rows)
    k = _count(rows, "success")
    low, high = wilson(k, n)
    outcomes: dict[str, int] = {}
    for r in rows:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    retried = [r for r in rows if (r.get("retries") or 0) > 0]
    return {
        "runs": n,
        "successes": k,
        "success_rate": round(k / n, 6) if n else None,
        "wilson95": [round(low, 6), round(high, 6)],
        "outcomes": dict(sorted(outcomes.items())),
        "converge_time_s": percentiles(r.get("converge_time_s") for r in rows),
        "hand_error_max_m": percentiles(r.get("hand_error_max_m") for r in rows),
        "runs_with_base_contacts": sum(1 for r in rows if (r.get("base_contacts") or 0) > 0),
        "runs_with_arm_contacts": sum(1 for r in rows if (r.get("arm_contacts") or 0) > 0),
        "subject_to_violations": sum(r.get("subject_to_violations") or 0 for r in rows),
        "knocks_hit": sum(r.get("knocks_hit") or 0 for r in rows),
        "knocks_recovered": sum(r.get("knocks_recovered") or 0 for r in rows),
        "knock_recovery_s": percentiles(r.get("knock_recovery_max_s") for r in rows),
        "runs_with_retries": len(retried),
        "retried_successes": sum(1 for r in retried if r.get("success")),
        "delivered": (
            _count(rows, "delivered") if any(r.get("delivered") is not None for r in rows) else None
        ),
        "wall_time_s": percentiles(r.get("wall_time_s") for r in rows),
    }


def aggregate(
    rows: Iterable[Mapping[str, Any]], *, planned: int, meta: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """``sweep.json``'s object: ``meta``, how many runs are done, each group, and all pooled."""
    rows = sorted(rows, key=lambda r: r["id"])
    groups: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["robot"], r["world"], r["mode"]), []).append(r)
    return {
        "version": 1,
        **(meta or {}),
        "runs_planned": planned,
        "runs_done": len(rows),
        "complete": len(rows) == planned,
        "groups": [
            {"robot": robot, "world": world, "mode": mode, **group_stats(g)}
            for (robot, world, mode), g in sorted(groups.items())
        ],
        "all": group_stats(rows),
    }
