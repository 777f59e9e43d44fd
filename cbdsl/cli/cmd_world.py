"""``cbdsl world list|show|plot``: inspect world files.

``world show FILE|NAME`` prints a summary (bounds, obstacles with what they stop,
targets, objects, start); ``--json`` prints the validated model instead.
``world plot FILE|NAME -o out.png`` draws the world from above. Obstacle kinds
depend on the robot's base height: ``--robot NAME|FILE`` takes it (and, for the
plot, the footprint's swing radius) from a robot file, ``--base-height`` and
``--footprint`` give them by hand and win over ``--robot``; without either, the
thesis's Pioneer 2 (0.215 m, 0.26 m).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cbdsl.world import World

__all__ = ["DEFAULT_BASE_HEIGHT", "DEFAULT_FOOTPRINT", "register", "summary"]

#: The thesis robot's base height [m] (Pioneer 2, section 5.1), for obstacle kinds.
DEFAULT_BASE_HEIGHT = 0.215
#: The thesis robot's swing radius [m] (section 5.1), drawn round the start.
DEFAULT_FOOTPRINT = 0.26


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive distance [m], not {text}")
    return value


def _robot_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        metavar="NAME|FILE",
        help="take the base's height (and footprint) from this robot file or shipped robot",
    )


def _base_of(args: argparse.Namespace) -> tuple[float, float]:
    """The base's height and swing radius [m]: the flags, else ``--robot``'s, else the thesis's."""
    height, footprint = DEFAULT_BASE_HEIGHT, DEFAULT_FOOTPRINT
    if args.robot is not None:
        from cbdsl.errors import UsageError
        from cbdsl.robot.catalog import robot_path
        from cbdsl.robot.description import load_description

        robot = load_description(robot_path(args.robot)).description
        if robot.base is None:
            raise UsageError(f"robot {args.robot!r} has no mobile base; give --base-height instead")
        height, footprint = float(robot.base.height), float(robot.base.swing_radius)
    if args.base_height is not None:
        height = args.base_height
    if getattr(args, "footprint", None) is not None:
        footprint = args.footprint
    return height, footprint


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("world", help="show or plot a world file")
    wsub = p.add_subparsers(dest="world_command", metavar="ACTION", parser_class=type(p))
    wsub.required = True

    ls = wsub.add_parser("list", help="list the shipped worlds")
    ls.set_defaults(handler=run_list)

    show = wsub.add_parser("show", help="print a summary of a world")
    show.add_argument("world", metavar="FILE|NAME", help="a world file or a shipped world's name")
    show.add_argument("--json", action="store_true", help="print the validated world as JSON")
    show.add_argument(
        "--base-height",
        type=_positive,
        default=None,
        metavar="M",
        help=f"height of the robot base [m], decides what obstacles stop "
        f"(default: --robot's, else {DEFAULT_BASE_HEIGHT})",
    )
    _robot_option(show)
    show.set_defaults(handler=run_show)

    plot = wsub.add_parser("plot", help="draw a world from above")
    plot.add_argument("world", metavar="FILE|NAME", help="a world file or a shipped world's name")
    plot.add_argument(
        "-o", "--output", required=True, metavar="OUT", help="image file (.png, .svg, .pdf …)"
    )
    plot.add_argument(
        "--base-height",
        type=_positive,
        default=None,
        metavar="M",
        help=f"height of the robot base [m] (default: --robot's, else {DEFAULT_BASE_HEIGHT})",
    )
    plot.add_argument(
        "--footprint",
        type=_positive,
        default=None,
        metavar="M",
        help=f"footprint radius drawn round the start [m] "
        f"(default: --robot's swing radius, else {DEFAULT_FOOTPRINT})",
    )
    _robot_option(plot)
    plot.set_defaults(handler=run_plot)


def run_list(args: argparse.Namespace) -> int:
    from cbdsl.world import load_world, shipped_worlds

    for name in shipped_worlds():
        world = load_world(name)
        print(f"{name:<24} {world.description}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    from cbdsl.world import load_world

    world = load_world(args.world)
    if args.json:
        print(world.model_dump_json(indent=2))
        return 0
    print(summary(world, _base_of(args)[0]))
    return 0


def run_plot(args: argparse.Namespace) -> int:
    from cbdsl.world import load_world
    from cbdsl.world.plot import plot_world

    world = load_world(args.world)
    height, footprint = _base_of(args)
    out = plot_world(world, args.output, height, footprint)
    print(f"wrote {out}")
    return 0


def summary(w: World, base_height: float) -> str:
    """The text ``world show`` prints."""
    from cbdsl.world.obstacles import obstacle_kind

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
