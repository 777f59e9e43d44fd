"""Plots of runs, in the manner of the thesis's figures (matplotlib, imported lazily).

:func:`plot_runs` draws Figures 5.3/5.5 (the world from above: obstacles,
targets, each run's base path and end-effector path) and 5.4/5.6 (the end
effector's x against z) side by side, one colour per run. Each object's path
is drawn too (from the ticks' recorded object poses, or reconstructed from the
grasp and release events, see :func:`cbdsl.report.replay.object_tracks`), with
a dot where it was grasped and a square where it was released. The legend sits
below both panels, so it covers nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cbdsl.errors import CbdslIOError
from cbdsl.report.log import RunLog

__all__ = ["plot_runs", "runs_figure"]

_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


def runs_figure(
    world: Any,
    runs: Mapping[str, RunLog],
    *,
    base_height: float,
    footprint_radius: float | None = None,
    title: str | None = None,
) -> Any:
    """The two-panel matplotlib ``Figure`` of ``runs`` (label → log) in ``world``."""
    from matplotlib.figure import Figure

    from cbdsl.world.plot import draw_world

    fig = Figure(figsize=(13, 5.5))
    top, side = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    draw_world(top, world, base_height, footprint_radius=footprint_radius)
    for (label, log), colour in zip(runs.items(), _COLOURS, strict=False):
        q = log.q_history()
        ee = log.ee_history()
        if len(q):
            top.plot(q[:, 0], q[:, 1], "-", color=colour, lw=2, label=f"base, {label}")
        if len(ee) and np.isfinite(ee).any():
            top.plot(ee[:, 0], ee[:, 1], "--", color=colour, lw=1.2, label=f"end effector, {label}")
            side.plot(ee[:, 0], ee[:, 2], "-", color=colour, lw=1.5, label=f"end effector, {label}")
        _draw_objects(top, side, world, log, colour, label)
    _draw_line_side(side, world)
    top.set_title("base and end effector from above")
    side.set_xlabel("x [m]")
    side.set_ylabel("z [m]")
    side.set_title("end effector: x against z")
    side.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    _legend_below(fig, (top, side))
    return fig


def plot_runs(
    world: Any,
    runs: Mapping[str, RunLog],
    path: str | Path,
    *,
    base_height: float,
    footprint_radius: float | None = None,
    title: str | None = None,
) -> Path:
    """Write :func:`runs_figure` of ``runs`` (label → log) in ``world`` to ``path``."""
    path = Path(path)
    fig = runs_figure(
        world, runs, base_height=base_height, footprint_radius=footprint_radius, title=title
    )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110, bbox_inches="tight")
    except (OSError, ValueError) as exc:
        raise CbdslIOError(f"cannot write {path}: {exc}") from None
    return path


def _draw_objects(top: Any, side: Any, world: Any, log: RunLog, colour: str, label: str) -> None:
    """Each object's path from above and in x–z, its grasps (●) and releases (■)."""
    from cbdsl.report.replay import grasp_marks, object_tracks

    for track in object_tracks(world, log):
        p = track.positions
        if not np.isfinite(p).any() or np.ptp(p[np.isfinite(p).all(axis=1)], axis=0).max() < 1e-6:
            continue  # never moved: draw_world shows where it stands
        name = f"path of {track.name}, {label}"
        for ax, (a, b) in ((top, (0, 1)), (side, (0, 2))):
            ax.plot(p[:, a], p[:, b], "-", color="#2ca02c", lw=1.6, alpha=0.9, label=name)
            for kind, at, _ in grasp_marks(log, track):
                marker = "o" if kind == "grasp" else "s"
                ax.plot(
                    at[a],
                    at[b],
                    marker,
                    ms=8,
                    mfc="#ff7f0e",
                    mec=colour,
                    mew=1.5,
                    ls="none",
                    label=f"{kind} of {track.name}, {label}",
                    zorder=5,
                )


def _legend_below(fig: Any, axes: tuple[Any, ...]) -> None:
    """One legend for ``axes`` under the figure, each label once."""
    handles: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    if handles:
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="upper center",
            bbox_to_anchor=(0.5, 0.0),
            ncol=min(4, len(handles)),
            fontsize=8,
            frameon=False,
        )


def _draw_line_side(ax: Any, world: Any) -> None:
    from cbdsl.world.targets import LineTarget

    for name, target in world.targets.items():
        if isinstance(target, LineTarget):
            (x0, _, z0), (x1, _, z1) = target.line
            ax.plot([x0, x1], [z0, z1], ":", color="purple", lw=2, label=f"target {name}")
