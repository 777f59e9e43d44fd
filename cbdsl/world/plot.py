"""Drawing a world from above with matplotlib: obstacles, targets, objects, start.

:func:`draw_world` draws onto an existing ``Axes`` (the report stage draws
trajectories over it); :func:`plot_world` makes a figure and saves it. Obstacles
are coloured by what they stop for a base of the given height (see
:func:`~cbdsl.world.obstacles.obstacle_kind`): the thesis's three types. Each is
labelled with its name and z range, since the view from above hides heights.

matplotlib is imported inside the functions, so importing :mod:`cbdsl.world`
stays light.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cbdsl.errors import CbdslIOError, UsageError
from cbdsl.world.obstacles import ObstacleKind, obstacle_kind
from cbdsl.world.targets import (
    BaseTarget,
    BoxTarget,
    LineTarget,
    PointTarget,
    PostureTarget,
    SphereTarget,
)
from cbdsl.world.world import World

__all__ = ["KIND_COLOURS", "KIND_LABELS", "draw_world", "plot_world", "world_figure"]

#: Fill colour per obstacle kind: base only, arm only, both.
KIND_COLOURS: dict[ObstacleKind, str] = {"base": "#d08c3a", "arm": "#4f81bd", "both": "#5a5a5a"}

#: Legend text per obstacle kind.
KIND_LABELS: dict[ObstacleKind, str] = {
    "base": "stops the base (floor block)",
    "arm": "stops the arm (overhang)",
    "both": "stops base and arm (wall)",
}


def draw_world(
    ax: Any, world: World, base_height: float, footprint_radius: float | None = None
) -> None:
    """Draw ``world`` from above onto the matplotlib ``ax`` (metres on both axes)."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    b = world.bounds
    ax.add_patch(
        Rectangle(
            (b.x[0], b.y[0]), b.x[1] - b.x[0], b.y[1] - b.y[0], fill=False, lw=1.5, ec="black"
        )
    )
    seen: set[str] = set()
    for name, ob in world.obstacles.items():
        kind = obstacle_kind(ob, base_height)
        label = None if kind in seen else KIND_LABELS[kind]
        seen.add(kind)
        hatch = "//" if kind == "arm" else None
        ax.add_patch(
            Polygon(
                ob.footprint,
                closed=True,
                fc=KIND_COLOURS[kind],
                ec="black",
                alpha=0.45 if kind == "arm" else 0.8,
                hatch=hatch,
                lw=0.8,
                label=label,
            )
        )
        cx, cy = ob.footprint.mean(axis=0)
        ax.annotate(
            f"{name}\nz {ob.z_min:g}–{ob.z_max:g} m",
            (cx, cy),
            ha="center",
            va="center",
            fontsize=6.5,
        )
    _draw_targets(ax, world, Circle, Rectangle)
    for n, (name, obj) in enumerate(world.objects.items()):
        x, y, _ = obj.at
        ax.add_patch(
            Circle(
                (x, y),
                max(obj.half_width, 0.06),
                fc="#2ca02c",
                ec="black",
                lw=0.6,
                zorder=3,
                label="object" if n == 0 else None,
            )
        )
        ax.annotate(name, (x, y), xytext=(4, -10), textcoords="offset points", fontsize=7)
    _draw_start(ax, world, footprint_radius, Circle)
    ax.set_xlim(b.x[0] - 0.2, b.x[1] + 0.2)
    ax.set_ylim(b.y[0] - 0.2, b.y[1] + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _draw_targets(ax: Any, world: World, Circle: Any, Rectangle: Any) -> None:
    first = {"base": True, "arm": True}
    for name, t in world.targets.items():
        if isinstance(t, PostureTarget):
            continue
        if isinstance(t, BaseTarget):
            x, y = t.base
            ax.plot(
                x, y, "^", color="#c0392b", ms=8, label="base target" if first["base"] else None
            )
            first["base"] = False
            if t.heading is not None:
                ax.arrow(
                    x,
                    y,
                    0.35 * math.cos(t.heading),
                    0.35 * math.sin(t.heading),
                    width=0.02,
                    color="#c0392b",
                    length_includes_head=True,
                )
            ax.annotate(name, (x, y), xytext=(5, 5), textcoords="offset points", fontsize=8)
            continue
        label = "end-effector target" if first["arm"] else None
        first["arm"] = False
        colour = "#8e44ad"
        if isinstance(t, PointTarget):
            x, y, _ = t.point
            ax.plot(x, y, "*", color=colour, ms=10, label=label)
        elif isinstance(t, LineTarget):
            (x0, y0, _), (x1, y1, _) = t.line
            ax.plot([x0, x1], [y0, y1], "--", color=colour, lw=2, label=label)
            x, y = (x0 + x1) / 2, (y0 + y1) / 2
        elif isinstance(t, BoxTarget):
            (x0, y0, _), (x1, y1, _) = t.box
            ax.add_patch(
                Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", ec=colour, label=label)
            )
            x, y = (x0 + x1) / 2, (y0 + y1) / 2
        elif isinstance(t, SphereTarget):
            x, y, _ = t.sphere
            ax.add_patch(Circle((x, y), t.radius, fill=False, ls="--", ec=colour, label=label))
        ax.annotate(
            name, (x, y), xytext=(5, -12), textcoords="offset points", fontsize=8, color=colour
        )


def _draw_start(ax: Any, world: World, footprint_radius: float | None, Circle: Any) -> None:
    s = world.start
    x, y = s.base
    r = footprint_radius if footprint_radius else 0.25
    ax.add_patch(
        Circle((x, y), r, fill=False, ec="black", lw=1.2, ls="-", label="start (footprint)")
    )
    ax.arrow(
        x,
        y,
        r * math.cos(s.heading),
        r * math.sin(s.heading),
        width=0.025,
        color="black",
        length_includes_head=True,
    )


def world_figure(world: World, base_height: float, footprint_radius: float | None = None) -> Any:
    """A matplotlib ``Figure`` of ``world`` from above, its legend right of the axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 7.5), dpi=120)
    ax = fig.add_subplot()
    draw_world(ax, world, base_height, footprint_radius)
    title = world.name or "world"
    ax.set_title(f"{title}: obstacles for a base {base_height:g} m high")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False)
    return fig


def plot_world(
    world: World,
    path: str | Path,
    base_height: float,
    footprint_radius: float | None = None,
) -> Path:
    """Draw ``world`` from above and save it to ``path`` (format from the suffix)."""
    fig = world_figure(world, base_height, footprint_radius)
    out = Path(path)
    formats = fig.canvas.get_supported_filetypes()
    suffix = out.suffix.lstrip(".").lower()
    if suffix not in formats:
        raise UsageError(
            f"unknown image format {out.suffix or '(no suffix)'!r} for {out}",
            choices=sorted(formats),
        )
    try:
        fig.savefig(out, bbox_inches="tight")
    except (OSError, ValueError) as exc:
        raise CbdslIOError(f"cannot write {out}: {exc}") from None
    return out
