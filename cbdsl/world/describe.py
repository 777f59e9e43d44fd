"""A world file's contents in words: bounds, obstacles (what they stop), targets, objects."""

from __future__ import annotations

from cbdsl.world.obstacles import obstacle_kind
from cbdsl.world.world import World

__all__ = ["describe_world"]


def describe_world(w: World, base_height: float) -> str:
    """The world in words, for a base ``base_height`` [m] high (``cbdsl world show``, the
    REPL's ``:world``)."""
    lines = [f"world {w.name}" + (f" ({w.source})" if w.source else "")]
    if w.description:
        lines.append(f"  {w.description}")
    lines.append(f"bounds: {w.bounds.describe()}")
    lines.append(
        f"obstacles: {len(w.obstacles)} (what they stop for a base {base_height:g} m high)"
    )
    width = max((len(n) for n in w.names), default=1)
    for name, ob in w.obstacles.items():
        x0, y0, x1, y1 = ob.footprint_bounds
        shape = "box" if ob.box is not None else f"polygon of {len(ob.footprint)}"
        lines.append(
            f"  {name:<{width}}  {obstacle_kind(ob, base_height):<4}  {shape}, "
            f"x {x0:g}–{x1:g} m, y {y0:g}–{y1:g} m, z {ob.z_min:g}–{ob.z_max:g} m"
        )
    lines.append(f"targets: {len(w.targets)}")
    for name, t in w.targets.items():
        tol = getattr(t, "tolerance", None)
        extra = f", tolerance {tol:g} m" if tol else ""
        lines.append(f"  {name:<{width}}  {t.describe()}{extra}")
    lines.append(f"objects: {len(w.objects)}")
    for name, obj in w.objects.items():
        lines.append(f"  {name:<{width}}  {obj.describe()}")
    lines.append(f"start: {w.start.describe()}")
    faults = w.perturbations.describe()
    if faults:
        lines.append(f"perturbations: {len(w.perturbations.events)} timed")
        lines.extend(f"  {line}" for line in faults)
    return "\n".join(lines)
