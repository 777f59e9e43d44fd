"""Plots of runs, in the manner of the thesis's figures (matplotlib, imported lazily).

:func:`plot_runs` draws Figures 5.3/5.5 (the world from above: obstacles,
targets, each run's base path and end-effector path) and 5.4/5.6 (the end
effector's x against z) side by side, one colour per run.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cbdsl.errors import CbdslIOError
from cbdsl.report.log import RunLog

__all__ = ["plot_runs"]

_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


def plot_runs(
    world: Any,
    runs: Mapping[str, RunLog],
    path: str | Path,
    *,
    base_height: float,
    footprint_radius: float | None = None,
    title: str | None = None,
) -> Path:
    """Write a two-panel figure of ``runs`` (label → log) in ``world`` to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cbdsl.world.plot import draw_world

    path = Path(path)
    fig, (top, side) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [3, 2]})
    draw_world(top, world, base_height, footprint_radius=footprint_radius)
    for (label, log), colour in zip(runs.items(), _COLOURS, strict=False):
        q = log.q_history()
        ee = log.ee_history()
        if len(q):
            top.plot(q[:, 0], q[:, 1], "-", color=colour, lw=2, label=f"base, {label}")
        if len(ee) and np.isfinite(ee).any():
            top.plot(ee[:, 0], ee[:, 1], "--", color=colour, lw=1.2, label=f"end effector, {label}")
            side.plot(ee[:, 0], ee[:, 2], "-", color=colour, lw=1.5, label=label)
    _draw_line_side(side, world)
    top.legend(loc="upper left", fontsize=8)
    top.set_title("base and end effector from above")
    side.set_xlabel("x [m]")
    side.set_ylabel("z [m]")
    side.set_title("end effector: x against z")
    side.grid(True, alpha=0.3)
    side.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    except (OSError, ValueError) as exc:
        raise CbdslIOError(f"cannot write {path}: {exc}") from None
    finally:
        plt.close(fig)
    return path


def _draw_line_side(ax: Any, world: Any) -> None:
    from cbdsl.world.targets import LineTarget

    for name, target in world.targets.items():
        if isinstance(target, LineTarget):
            (x0, _, z0), (x1, _, z1) = target.line
            ax.plot([x0, x1], [z0, z1], ":", color="purple", lw=2, label=f"target {name}")
