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

__all__ = ["DEFAULT_BASE_HEIGHT", "DEFAULT_FOOTPRINT", "register"]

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

    show = _world_action(wsub, "show", "print a summary of a world")
    show.add_argument("--json", action="store_true", help="print the validated world as JSON")
    _robot_option(show)
    show.set_defaults(handler=run_show)

    plot = _world_action(wsub, "plot", "draw a world from above")
    plot.add_argument(
        "-o", "--output", required=True, metavar="OUT", help="image file (.png, .svg, .pdf …)"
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


def _world_action(
    wsub: argparse._SubParsersAction, name: str, help: str
) -> argparse.ArgumentParser:
    """A ``world`` action taking a world and the robot base's height (``--base-height``)."""
    p = wsub.add_parser(name, help=help)
    p.add_argument("world", metavar="FILE|NAME", help="a world file or a shipped world's name")
    p.add_argument(
        "--base-height",
        type=_positive,
        default=None,
        metavar="M",
        help=f"height of the robot base [m], decides what obstacles stop "
        f"(default: --robot's, else {DEFAULT_BASE_HEIGHT})",
    )
    return p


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
    from cbdsl.world.describe import describe_world

    print(describe_world(world, _base_of(args)[0]))
    return 0


def run_plot(args: argparse.Namespace) -> int:
    from cbdsl.world import load_world
    from cbdsl.world.plot import plot_world

    world = load_world(args.world)
    height, footprint = _base_of(args)
    out = plot_world(world, args.output, height, footprint)
    print(f"wrote {out}")
    return 0
