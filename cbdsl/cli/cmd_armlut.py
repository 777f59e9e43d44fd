"""``cbdsl armlut NAME [--cells …] [--world W --base X Y THETA [--target T]] [--json]``.

Builds (or loads from the disk cache) a robot arm's C-space lookup tables and
prints what they hold: the grid, the table size, the cache key, how the build
went, the end-effector reach per cell (``r_cell``) and the share of cells the
floor, ceiling and base body block. With ``--world`` and ``--base`` it maps that
world into the arm's grid at the base pose, as the H controller does when the
base moves: obstacle cells and, with ``--target``, goal cells.

``--cells`` replaces the Manip grid's cell counts (same ranges); ``--degrees``
reads THETA in degrees; ``--no-cache`` neither reads nor writes the cache.
"""

from __future__ import annotations

import argparse
import math
import time

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("armlut", help="build an arm's C-space lookup tables, map a world into them")
    p.add_argument("name", metavar="NAME", help="a shipped robot's name or a robot file")
    p.add_argument(
        "--cells",
        nargs="+",
        type=int,
        metavar="N",
        help="cells per arm joint (default: the file's)",
    )
    p.add_argument("--world", metavar="FILE|NAME", help="a world to map at --base")
    p.add_argument(
        "--base",
        nargs=3,
        type=float,
        metavar=("X", "Y", "THETA"),
        help="base pose: x [m], y [m], θ [rad, or degrees with --degrees]",
    )
    p.add_argument("--target", metavar="NAME", help="a target of the world: mark its goal cells")
    p.add_argument(
        "--tolerance", type=float, metavar="TOL", help="goal tolerance [m] (or [rad] for postures)"
    )
    p.add_argument("--degrees", action="store_true", help="THETA in degrees")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the disk cache")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from cbdsl.cspace import ArmLookup, arm_masks
    from cbdsl.errors import UsageError
    from cbdsl.fields.grid import GridSpec
    from cbdsl.robot import load_robot

    if args.world is None and (args.base is not None or args.target is not None):
        raise UsageError("--base and --target need --world")
    if args.world is not None and args.base is None:
        raise UsageError("--world needs --base X Y THETA")
    robot = load_robot(args.name)
    grid = robot.manip.grid_spec()
    if args.cells is not None:
        if len(args.cells) != grid.ndim or min(args.cells) < 2:
            raise UsageError(
                f"--cells takes {grid.ndim} counts of at least 2 (one per arm joint: "
                f"{', '.join(robot.manip.coordinates)})"
            )
        grid = GridSpec(cells=tuple(args.cells), lower=grid.lower, upper=grid.upper)
    t0 = time.perf_counter()
    lookup = ArmLookup.build(robot, grid, cache=not args.no_cache)
    built = time.perf_counter() - t0
    fixed = lookup.fixed_obstacle_cells()
    reach = np.asarray(lookup.cell_reach)
    report = {
        "robot": robot.name,
        "cells": list(grid.cells),
        "size": lookup.size,
        "points": list(lookup.point_names),
        "megabytes": lookup.nbytes / 2**20,
        "key": lookup.key,
        "loaded": lookup.loaded,
        "seconds": built,
        "ee_outside_voxels": int(np.count_nonzero(np.asarray(lookup.ee_voxel) < 0)),
        "voxels": {
            "cells": list(lookup.voxel_grid.cells),
            "cell_size": lookup.voxel_grid.cell_size,
            "lower": [float(v) for v in lookup.voxel_grid.lower],
            "upper": [float(v) for v in lookup.voxel_grid.upper],
        },
        "r_cell": [float(reach.min()), float(np.median(reach)), float(reach.max())],
        "fixed_obstacle_share": float(fixed.mean()),
    }
    if args.world is not None:
        report.update(_world_report(args, lookup, arm_masks))
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(_text(report))
    return 0


def _world_report(args: argparse.Namespace, lookup, arm_masks) -> dict:
    from cbdsl.world import load_world

    world = load_world(args.world)
    x, y, theta = args.base
    pose = (x, y, math.radians(theta) if args.degrees else theta)
    t0 = time.perf_counter()
    obstacles, goals = arm_masks(lookup, world, pose, args.target, tolerance=args.tolerance)
    out = {
        "world": world.name,
        "base": list(pose),
        "obstacle_share": float(obstacles.mean()),
        "map_seconds": time.perf_counter() - t0,
    }
    if args.target is not None:
        out["target"] = args.target
        out["goal_cells"] = int(goals.sum())
    return out


def _text(r: dict) -> str:
    cells = " × ".join(str(n) for n in r["cells"])
    how = "loaded from the cache" if r["loaded"] else "built"
    lo, med, hi = (1e3 * v for v in r["r_cell"])
    lines = [
        f"arm lookup tables of {r['robot']}: {cells} = {r['size']:,} cells, "
        f"{len(r['points'])} points ({', '.join(r['points'])}), {r['megabytes']:.1f} MiB",
        f"  {how} in {1e3 * r['seconds']:.0f} ms; key {r['key'][:16]}…",
        f"  r_cell (end-effector reach within a cell): {lo:.0f} / {med:.0f} / {hi:.0f} mm "
        "(min / median / max)",
        f"  voxel map: {' × '.join(map(str, r['voxels']['cells']))} voxels of "
        f"{1e3 * r['voxels']['cell_size']:g} mm, "
        f"[{', '.join(f'{v:.3f}' for v in r['voxels']['lower'])}]–"
        f"[{', '.join(f'{v:.3f}' for v in r['voxels']['upper'])}] m (arm base frame)",
        f"  end effector outside the voxel map in {r['ee_outside_voxels']:,} cells",
        f"  blocked by a floor at z = 0 and the base body: {100 * r['fixed_obstacle_share']:.1f} %",
    ]
    if "world" in r:
        x, y, theta = r["base"]
        lines.append(
            f"{r['world']} at base ({x:g}, {y:g}, {math.degrees(theta):g}°): "
            f"{100 * r['obstacle_share']:.1f} % obstacle cells "
            f"(mapped in {1e3 * r['map_seconds']:.0f} ms)"
        )
        if "target" in r:
            lines.append(
                f"  goal cells for {r['target']!r}: {r['goal_cells']:,} (obstacles excluded)"
            )
    return "\n".join(lines)
