"""``cbdsl robots``, ``cbdsl robot show NAME`` and ``cbdsl kin NAME``: robots at the terminal.

* ``robots`` lists the shipped robots: name, base type, resources, degrees of freedom.
* ``robot show NAME`` prints a robot's control coordinates, resources, joints with
  their limits, grids and link capsules.
* ``kin NAME [--base X Y THETA] [--q Q1 … Qn] [--frame F] [--degrees] [--json]``
  prints a frame's world position [m], rotation, 6×n Jacobian over the base and
  Manip coordinates, and the manipulability of its translational Jacobian over the
  Manip joints. ``--q`` gives the Manip joints in order (the file's neutral values
  otherwise); ``--degrees`` reads revolute joints and THETA in degrees.

NAME is a shipped robot's name or a path to a robot file. Output is SI (m, rad).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the shipped robots")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(handler=run_robots)

    p = sub.add_parser("robot", help="inspect a robot description")
    rsub = p.add_subparsers(dest="robot_command", metavar="ACTION", parser_class=type(p))
    rsub.required = True
    show = rsub.add_parser("show", help="print a robot's resources, joints, limits and grids")
    show.add_argument("name", metavar="NAME", help="a shipped robot's name or a robot file")
    show.add_argument("--frames", action="store_true", help="also list every frame")
    show.add_argument("--json", action="store_true", help="print JSON")
    show.set_defaults(handler=run_show)

    p = sub.add_parser("kin", help="forward kinematics, Jacobian and manipulability of a frame")
    p.add_argument("name", metavar="NAME", help="a shipped robot's name or a robot file")
    p.add_argument(
        "--base",
        nargs=3,
        type=float,
        metavar=("X", "Y", "THETA"),
        help="base pose: x [m], y [m], θ [rad, or degrees with --degrees] (default 0 0 0)",
    )
    p.add_argument(
        "--q",
        nargs="+",
        type=float,
        metavar="Q",
        help="the Manip joints in order (default neutral)",
    )
    p.add_argument(
        "--frame", default=None, help="the frame (default: the Manip resource's end effector)"
    )
    p.add_argument(
        "--degrees", action="store_true", help="revolute joint angles and THETA in degrees"
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=run_kin)


# -- robots ------------------------------------------------------------------------


def run_robots(args: argparse.Namespace) -> int:
    from cbdsl.robot import load_robot, robot_names

    rows: list[dict[str, Any]] = []
    for name in robot_names():
        robot = load_robot(name)
        rows.append(
            {
                "name": robot.name,
                "base": robot.base.type if robot.base else "fixed",
                "resources": [r.name for r in robot.resources],
                "dof": robot.nq,
                "title": robot.title,
            }
        )
    if args.json:
        print(json.dumps(rows, indent=2, ensure_ascii=False))
        return 0
    print(f"{'name':<18} {'base':<13} {'resources':<24} {'DoF':>3}  title")
    for row in rows:
        print(
            f"{row['name']:<18} {row['base']:<13} {', '.join(row['resources']):<24} "
            f"{row['dof']:>3}  {row['title']}"
        )
    return 0


# -- robot show ----------------------------------------------------------------------


def _fmt(value: float, unit: str) -> str:
    if math.isinf(value):
        return "−∞" if value < 0 else "∞"
    if unit == "rad":
        return f"{math.degrees(value):.4g}°"
    return f"{value:.4g} {unit}"


def _show_data(robot: Any) -> dict[str, Any]:
    units = robot.coordinate_units
    out: dict[str, Any] = {
        "name": robot.name,
        "title": robot.title,
        "file": str(robot.path),
        "coordinates": list(robot.coordinate_names),
        "units": list(units),
        "neutral": robot.neutral.tolist(),
        "locked": robot.locked,
        "renamed_frames": robot.renamed_frames,
        "base": robot.base.model_dump() if robot.base else None,
        "frames": list(robot.frame_names),
        "resources": [],
    }
    for r in robot.resources:
        entry = r.model_dump()
        entry["units"] = [units[i] for i in r.indices]
        entry["lower"] = [None if math.isinf(v) else v for v in r.lower]
        entry["upper"] = [None if math.isinf(v) else v for v in r.upper]
        out["resources"].append(entry)
    return out


def _voxels_text(voxels: Any) -> str:
    if voxels is None:
        return "sized from the arm's reach (at most 96³ voxels)"
    if voxels.lower is None:
        return f"sized from the arm's reach, voxels of {voxels.cell_size:g} m"
    lo, hi = (", ".join(f"{v:g}" for v in c) for c in (voxels.lower, voxels.upper))
    return f"[{lo}]–[{hi}] m, voxels of {voxels.cell_size:g} m (set in the file)"


def _print_srdf(robot: Any) -> None:
    """The SRDF's arm postures and how many collision pairs it disables, if it names one."""
    from cbdsl.robot.description import load_description
    from cbdsl.robot.srdf import arm_postures, robot_srdf

    srdf = robot_srdf(load_description(robot.path))
    if srdf is None:
        return
    postures = arm_postures(srdf, robot.manip.joints)
    names = ", ".join(postures) or "none for the arm"
    print(f"  SRDF {srdf.file}")
    print(f"    postures (usable in every world): {names}")
    print(
        f"    {len(srdf.disabled_collisions)} disabled collision pairs "
        "(kept; cbdsl checks no link against another link)"
    )


def run_show(args: argparse.Namespace) -> int:
    from cbdsl.robot import load_robot

    robot = load_robot(args.name)
    if args.json:
        print(json.dumps(_show_data(robot), indent=2, ensure_ascii=False))
        return 0
    m = robot.pinocchio_model
    print(f"{robot.name}: {robot.title}")
    print(f"  file: {robot.path}")
    print(
        f"  Pinocchio model: {m.njoints - 1} joints, nq {m.nq}, nv {m.nv}, {len(m.frames)} frames"
    )
    units = robot.coordinate_units
    coords = ", ".join(f"{n} [{u}]" for n, u in zip(robot.coordinate_names, units, strict=True))
    print(f"  control coordinates ({robot.nq}): {coords}")
    if robot.locked:
        locked = ", ".join(f"{k} = {v:g}" for k, v in robot.locked.items())
        print(f"  locked joints: {locked}")
    if robot.renamed_frames:
        renamed = ", ".join(f"{k} → {v}" for k, v in robot.renamed_frames.items())
        print(f"  renamed arm frames: {renamed}")
    b = robot.base
    if b is not None:
        foot = (
            f"radius {b.footprint_radius:g} m"
            if b.footprint_radius is not None
            else f"polygon, {len(b.footprint or ())} vertices, swing radius {b.swing_radius:.3g} m"
        )
        wheel = f", wheel base {b.wheel_base:g} m" if b.wheel_base else ""
        print(
            f"  base: {b.type}, footprint {foot}, height {b.height:g} m{wheel}, mass {b.mass:g} kg"
        )
        print(
            f"        limits {b.max_linear_velocity:g} m/s, {b.max_linear_acceleration:g} m/s², "
            f"{math.degrees(b.max_angular_velocity):.4g}°/s, "
            f"{math.degrees(b.max_angular_acceleration):.4g}°/s²"
        )
    print("  resources:")
    for r in robot.resources:
        aliases = f" (also {', '.join(r.aliases)})" if r.aliases else ""
        print(f"    {r.name}{aliases}: {r.kind}, σ {r.sensor}, τ {r.actuator}, q{list(r.indices)}")
        if r.ee:
            print(f"      end effector {r.ee}, arm base frame {r.base_frame}")
        if r.joints:
            print(f"      joints: {', '.join(r.joints)}")
        print(
            f"      {'coordinate':<14} {'lower':>10} {'upper':>10} {'velocity':>12} {'neutral':>10}"
        )
        for i, name, lo, hi, v in zip(
            r.indices, r.coordinates, r.lower, r.upper, r.velocity, strict=True
        ):
            u = units[i]
            print(
                f"      {name:<14} {_fmt(lo, u):>10} {_fmt(hi, u):>10} "
                f"{_fmt(v, u) + '/s':>12} {_fmt(robot.neutral[i], u):>10}"
            )
        if r.grid_cells is not None:
            cells = " × ".join(str(c) for c in r.grid_cells)
            if r.grid_lower is None:
                print(f"      grid {cells} over the world's (x, y) bounds")
            else:
                spans = " × ".join(
                    f"[{_fmt(lo, units[i])}, {_fmt(hi, units[i])}]"
                    for i, lo, hi in zip(
                        r.grid_indices, r.grid_lower, r.grid_upper or (), strict=True
                    )
                )
                print(f"      grid {cells} over {spans}")
        elif r.kind != "gripper":
            print("      no C-space grid")
        for link in r.links:
            print(f"      link {link.start} → {link.end}, radius {link.radius:g} m")
        if r.kind == "arm" and r.links:
            print(f"      voxel map: {_voxels_text(r.voxels)}")
    _print_srdf(robot)
    if args.frames:
        print(f"  frames ({len(robot.frame_names)}): {', '.join(robot.frame_names)}")
    return 0


# -- kin ---------------------------------------------------------------------------------


def _configuration(robot: Any, args: argparse.Namespace) -> Any:
    import numpy as np

    from cbdsl.errors import UsageError

    q = robot.neutral.copy()
    units = robot.coordinate_units
    manip = robot.manip
    if args.q is not None:
        if len(args.q) != manip.dof:
            raise UsageError(
                f"--q takes {manip.dof} values for {robot.name}'s Manip joints, not {len(args.q)}",
                expected=(", ".join(manip.coordinates),),
            )
        for i, value in zip(manip.indices, args.q, strict=True):
            q[i] = math.radians(value) if args.degrees and units[i] == "rad" else value
    if args.base is not None:
        base = robot.base_resource
        if base is None:
            raise UsageError(f"{robot.name} has no mobile base; drop --base")
        x, y, theta = args.base
        q[list(base.indices)] = [x, y, math.radians(theta) if args.degrees else theta]
    if not np.all(np.isfinite(q)):
        raise UsageError("--q and --base take finite numbers")
    return q


def run_kin(args: argparse.Namespace) -> int:
    import numpy as np

    from cbdsl.errors import UsageError
    from cbdsl.robot import load_robot

    robot = load_robot(args.name)
    if robot.find_resource("Manip") is None:  # pragma: no cover - files always have one
        raise UsageError(f"{robot.name} has no Manip resource")
    frame: str | None = args.frame if args.frame is not None else robot.manip.ee
    assert frame is not None  # an arm resource always names its end effector (default "ee")
    if frame not in robot.frame_names:
        import difflib

        near = difflib.get_close_matches(frame, robot.frame_names, n=1, cutoff=0.5)
        raise UsageError(
            f"robot {robot.name} has no frame {frame!r}",
            choices=tuple(robot.frame_names),
            hint=f"did you mean {near[0]!r}?" if near else None,
        )
    q = _configuration(robot, args)
    for i in robot.manip.indices:
        if not robot.lower[i] <= q[i] <= robot.upper[i]:
            u = robot.coordinate_units[i]
            print(
                f"cbdsl: note: {robot.coordinate_names[i]} = {_fmt(q[i], u)} lies outside its "
                f"limits [{_fmt(robot.lower[i], u)}, {_fmt(robot.upper[i], u)}]",
                file=sys.stderr,
            )
    names = [
        n
        for r in ("Base", "Manip")
        if robot.find_resource(r)
        for n in robot.resource(r).coordinates
    ]
    dofs = [
        i for r in ("Base", "Manip") if robot.find_resource(r) for i in robot.resource(r).indices
    ]
    fk = robot.frame_kinematics(q, frame, np.array(dofs))
    w = robot.manipulability(q, frame, "Manip")
    if args.json:
        print(
            json.dumps(
                {
                    "robot": robot.name,
                    "frame": frame,
                    "q": dict(zip(robot.coordinate_names, q.tolist(), strict=True)),
                    "columns": names,
                    "position": fk.position.tolist(),
                    "rotation": fk.rotation.tolist(),
                    "jacobian": fk.jacobian.tolist(),
                    "manipulability": w,
                },
                indent=2,
            )
        )
        return 0
    units = robot.coordinate_units
    shown = ", ".join(
        f"{n} = {_fmt(v, u)}" for n, v, u in zip(robot.coordinate_names, q, units, strict=True)
    )
    print(f"{robot.name}, frame {frame}")
    print(f"  q: {shown}")
    print("  position [m]: " + "  ".join(f"{v: .6f}" for v in fk.position))
    print("  rotation:")
    for row in fk.rotation:
        print("    " + "  ".join(f"{v: .6f}" for v in row))
    print("  jacobian (world-aligned; rows vx vy vz [m/s] then ωx ωy ωz [rad/s], per unit rate")
    print("  of each coordinate: x, y in m/s, angles in rad/s):")
    width = max(11, *(len(n) + 1 for n in names))
    print("      " + "".join(f"{n:>{width}}" for n in names))
    for label, row in zip(("vx", "vy", "vz", "ωx", "ωy", "ωz"), fk.jacobian, strict=True):
        print(f"    {label}" + "".join(f"{v:>{width}.5f}" for v in row))
    print(f"  manipulability (translational Jacobian over Manip): {w:.6g}")
    return 0
