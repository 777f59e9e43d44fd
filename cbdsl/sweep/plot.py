"""``sweep.png``: success against each perturbation's size, and the distribution of durations.

One panel per fault size the spec draws (:func:`cbdsl.sweep.draw.size_columns`):
every run as a dot at its size (1 success, 0 not, spread a little so dots do
not hide each other), and the success rate of each of five equal bins with its
Wilson 95 % interval. A last panel is the histogram of simulated durations,
successes and the rest stacked.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cbdsl.sweep.aggregate import wilson
from cbdsl.sweep.draw import size_columns
from cbdsl.sweep.spec import PerturbSpec

__all__ = ["BINS", "binned_rates", "plot_sweep"]

#: Bins of each size panel.
BINS = 5


def _number(value: Any) -> float | None:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def binned_rates(
    sizes: np.ndarray, ok: np.ndarray, bins: int = BINS
) -> list[tuple[float, int, int, float, float]]:
    """Per bin of ``sizes``: (centre, runs, successes, Wilson low, high); empty bins left out."""
    if not len(sizes):
        return []
    lo, hi = float(sizes.min()), float(sizes.max())
    edges = np.linspace(lo, hi if hi > lo else lo + 1.0, bins + 1)
    which = np.clip(np.searchsorted(edges, sizes, side="right") - 1, 0, bins - 1)
    out = []
    for b in range(bins):
        sel = which == b
        n, k = int(sel.sum()), int(ok[sel].sum())
        if n:
            low, high = wilson(k, n)
            out.append((0.5 * (edges[b] + edges[b + 1]), n, k, low, high))
    return out


def _size_panel(ax, rows: Sequence[dict[str, Any]], column: str, label: str) -> None:
    pairs = [(_number(r.get(column)), bool(r.get("success"))) for r in rows]
    pairs = [(abs(v), ok) for v, ok in pairs if v is not None]
    ax.set_xlabel(label)
    ax.set_ylim(-0.1, 1.1)
    if not pairs:
        ax.text(0.5, 0.5, "not drawn", transform=ax.transAxes, ha="center")
        return
    sizes = np.array([p[0] for p in pairs])
    ok = np.array([p[1] for p in pairs])
    spread = np.random.default_rng(0).uniform(-0.04, 0.04, len(ok))
    ax.scatter(sizes, ok + spread, s=10, c=np.where(ok, "tab:green", "tab:red"), alpha=0.6)
    rates = binned_rates(sizes, ok)
    centres = [r[0] for r in rates]
    rate = np.array([r[2] / r[1] for r in rates])
    err = np.array(
        [
            [p - r[3] for p, r in zip(rate, rates, strict=True)],
            [r[4] - p for p, r in zip(rate, rates, strict=True)],
        ]
    )
    ax.errorbar(centres, rate, yerr=err, fmt="o-", color="black", capsize=3, label="rate, 95 %")
    ax.set_ylabel("success")


def _duration_panel(ax, rows: Sequence[dict[str, Any]]) -> None:
    ok = [_number(r.get("sim_time_s")) for r in rows if r.get("success")]
    bad = [_number(r.get("sim_time_s")) for r in rows if not r.get("success")]
    ok = [v for v in ok if v is not None]
    bad = [v for v in bad if v is not None]
    if ok or bad:
        ax.hist(
            [ok, bad],
            bins=15,
            stacked=True,
            color=["tab:green", "tab:red"],
            label=["success", "other"],
        )
        ax.legend(fontsize="small")
    ax.set_xlabel("simulated duration [s]")
    ax.set_ylabel("runs")


def plot_sweep(rows: Sequence[dict[str, Any]], spec: PerturbSpec, path: Path) -> Path | None:
    """Write the figure to ``path`` atomically; None (and no file) when there are no rows."""
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cbdsl.report.writers import atomic_path

    panels = size_columns(spec)
    n = len(panels) + 1
    cols = min(n, 3)
    rows_n = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 3.2 * rows_n), squeeze=False)
    flat = list(axes.flat)
    for ax, (column, label) in zip(flat, panels, strict=False):  # flat has one more
        _size_panel(ax, rows, column, label)
    _duration_panel(flat[len(panels)], rows)
    for ax in flat[n:]:
        ax.axis("off")
    k = sum(1 for r in rows if r.get("success"))
    low, high = wilson(k, len(rows))
    fig.suptitle(
        f"{k} of {len(rows)} runs succeeded ({100 * k / len(rows):.0f} %, "
        f"Wilson 95 % {100 * low:.0f}–{100 * high:.0f} %)"
    )
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return path
