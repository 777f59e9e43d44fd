"""Binding: a checked policy, its robot and its world → a :class:`BoundPolicy`.

:func:`bind` runs every static check first (the language's and the file-level
binding checks of :mod:`cbdsl.binding.checks`) and refuses a policy with any
error, so a policy that ``cbdsl check`` rejects never runs, and one it accepts
fails here only for what needs the robot's kinematics or the fields (a
Cartesian goal no arm configuration reaches, a goal cut off by obstacles),
reported at the atom's span before the first tick.

Each top-level step of ``main`` becomes a composition tree of controller
instances; every atom is built by the type it names
(:mod:`cbdsl.binding.controller_type`), knowing the atoms that dominate it (so that
``hold=ee`` can find the goal manifold it holds). Atoms that are written the
same way in several steps share their expensive parts (fields, lookup tables)
through the environment's cache.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from cbdsl.binding.bound import Actuation, BoundPolicy, BoundStep
from cbdsl.binding.checks import check_context, top_level_steps
from cbdsl.binding.controller_type import build_atom
from cbdsl.binding.factories import BindEnv, name_argument
from cbdsl.composition.sequence import Link
from cbdsl.composition.tree import (
    BaseAcceleration,
    Concurrent,
    Leaf,
    Mode,
    Node,
    NoSideslip,
    PositionLimits,
    SubjectTo,
)
from cbdsl.errors import BindingError, CbdslError, CheckError, Diagnostic, Severity
from cbdsl.syntax import ast
from cbdsl.syntax.checker import step_settings
from cbdsl.syntax.formatter import format_expression

__all__ = [
    "BRAKING",
    "BRAKING_BAND",
    "COARSE_ARM",
    "LIMIT_MARGIN",
    "actuation_of",
    "bind",
    "bind_file",
    "limit_margins",
]

#: Time [s] in which a coordinate may close its distance to a limit: approaching a joint
#: limit slows the whole composition down smoothly (a base cannot stop within a tick).
BRAKING = 0.5
#: How near a limit [rad] an arm joint's braking row starts.
BRAKING_BAND = 0.5

#: An arm whose median ``r_cell`` exceeds this share of its reach is warned of: within
#: ``tolerance + r_cell`` of a hand target H steers by the exact residual (straight at
#: the target), so on such a grid most of a reach is not steered round obstacles.
COARSE_ARM = 0.25

#: Within this of a position limit [rad or m] (and at most 2 % of the range), no step may
#: push further out: about one control period at a joint's nominal rate.
LIMIT_MARGIN = 0.02


def _atoms(expr: ast.Expr) -> list[ast.Controller]:
    if isinstance(expr, ast.Controller):
        return [expr]
    if isinstance(expr, ast.SubjectTo):
        return _atoms(expr.dominant) + _atoms(expr.subordinate)
    if isinstance(expr, ast.Concurrent):
        return [a for m in expr.members for a in _atoms(m)]
    return []


def _node(expr: ast.Expr, env: BindEnv, dominants: tuple[ast.Controller, ...]) -> Node:
    if isinstance(expr, ast.Controller):
        local = BindEnv(env.robot, env.world, env.options, dominants, env.cache, env.notes)
        return Leaf(build_atom(expr, local))
    if isinstance(expr, ast.SubjectTo):
        dom = _node(expr.dominant, env, dominants)
        sub = _node(expr.subordinate, env, dominants + tuple(_atoms(expr.dominant)))
        return SubjectTo(sub, dom)
    if isinstance(expr, ast.Concurrent):
        return Concurrent(tuple(_node(m, env, dominants) for m in expr.members))
    raise BindingError("a sequence cannot stand inside ◁ or ;", span=expr.span)


def actuation_of(robot) -> Actuation:
    """Where base, arm and gripper sit in the robot's control coordinates, with limits."""
    base = robot.base_resource
    manip = robot.find_resource("Manip")
    grip = robot.gripper

    def block(r) -> slice | None:
        if r is None:
            return None
        idx = list(r.indices)
        return slice(idx[0], idx[-1] + 1)

    limits = np.asarray(robot.velocity, dtype=float).copy()
    speed = None
    sideslip, lookahead, acceleration = None, 0.0, None
    if base is not None and robot.base is not None:
        speed = robot.base.max_linear_velocity
        limits[list(base.indices)] = [speed, speed, robot.base.max_angular_velocity]
        if robot.base.type == "differential":
            sideslip = NoSideslip(*(int(i) for i in base.indices))
            lookahead = robot.base.lookahead
        x, y, theta = (int(i) for i in base.indices)
        acceleration = BaseAcceleration(
            x,
            y,
            theta,
            robot.base.max_linear_acceleration,
            robot.base.max_angular_acceleration,
            holonomic=robot.base.type == "holonomic",
        )
    return Actuation(
        sideslip=sideslip,
        lookahead=lookahead,
        coordinates=tuple(robot.coordinate_names),
        base=block(base),
        arm=block(manip),
        gripper=int(grip.indices[0]) if grip is not None else None,
        velocity_limits=limits,
        base_speed=speed,
        acceleration=acceleration,
    )


def limit_margins(lower, upper) -> np.ndarray:
    """How far inside each position limit a composition keeps its coordinate.

    ``LIMIT_MARGIN`` in the coordinate's unit ([rad] or [m]), but at most 2 % of
    the range, so that a small range (a gripper's opening [m]) keeps a small one.
    Controllers aiming at a limit (G's open and close) aim this far inside it.
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    with np.errstate(invalid="ignore"):
        span = np.where(np.isfinite(upper - lower), upper - lower, np.inf)
    return np.minimum(LIMIT_MARGIN, 0.02 * span)


def _limits(robot) -> PositionLimits:
    """The robot's position limits, each with its :func:`limit_margins` margin."""
    lower, upper = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    band = np.zeros(len(lower))
    manip = robot.find_resource("Manip")
    if manip is not None:
        band[list(manip.indices)] = BRAKING_BAND  # the arm's joints brake; base and gripper do not
    margin = limit_margins(lower, upper)
    return PositionLimits(lower, upper, margin, braking=BRAKING, band=band)


def _step_settings(main: ast.Expr) -> list[dict[str, float | int]]:
    """Each top-level step's own settings (``@ {timeout = …, retries = …}``), checked."""
    steps = main.steps if isinstance(main, ast.Sequence) else (main,)
    return [step_settings(s) if isinstance(s, ast.AnnotatedStep) else {} for s in steps]


def _coarse_arm_notes(env: BindEnv, main: ast.Expr) -> list[Diagnostic]:
    """A located warning for each hand target an arm H on a coarse grid reaches straight.

    Within ``tolerance + r_cell`` of its target H moves the hand by the exact residual,
    which steers round no obstacle. When a typical cell's ``r_cell`` is over
    :data:`COARSE_ARM` of the arm's reach, that zone is most of the workspace.
    """
    from cbdsl.world.targets import PostureTarget

    lookup = env.cache.get(("arm_lookup",))
    if lookup is None:
        return []
    r_cell, reach = lookup.reach_figures()
    if reach <= 0.0 or r_cell <= COARSE_ARM * reach:
        return []
    notes, seen = [], set()
    for step in top_level_steps(main):
        for atom in _atoms(step):
            if atom.type.text != "H" or not atom.args or name_argument(atom, 0) in seen:
                continue
            if env.robot.resource(atom.resources[0].text).kind != "arm":
                continue
            name = name_argument(atom, 0)
            target = env.world.targets.get(name)
            if target is None or isinstance(target, PostureTarget):
                continue
            seen.add(name)
            cells = " × ".join(map(str, lookup.shape))
            notes.append(
                Diagnostic(
                    severity=Severity.WARNING,
                    message=(
                        f"{format_expression(atom)}: on the {cells} grid a cell's hand moves "
                        f"{r_cell:.2f} m (median r_cell; the arm reaches {reach:.2f} m), so "
                        f"within about {r_cell:.2f} m of {name!r} H moves the hand straight "
                        "at it, steering round no obstacle; only farther out does its field "
                        "find a way round"
                    ),
                    span=atom.args[0].span,
                    hint="keep the straight way to the target clear (the run's summary "
                    "counts arm contacts), or give the arm more cells per joint",
                )
            )
    return notes


def _unseen_notes(env: BindEnv) -> list[Diagnostic]:
    """A located warning for each obstacle the arm's voxel map may not see.

    Only a box set in the robot file (``resources.Manip.voxels`` with ``lower`` and
    ``upper``) can miss one: the default map holds the arm's whole reach
    (:mod:`cbdsl.cspace.arm_coverage`). Checked when an arm H was bound.
    """
    from cbdsl.binding.harmonic import _base_positions
    from cbdsl.cspace.arm_coverage import unseen_obstacles

    lookup = env.cache.get(("arm_lookup",))
    if lookup is None:
        return []
    setting = env.robot.manip.voxels
    if setting is None or setting.lower is None or len(lookup.link_radii) == 0:
        return []
    vg = lookup.voxel_grid
    bases, slack = _base_positions(env)
    found = unseen_obstacles(
        env.world,
        lookup.point_table,
        float(np.max(lookup.link_radii)),
        (vg.lower, vg.upper),
        lookup.mount,
        bases,
        slack,
    )
    notes = []
    for unseen in found:
        if unseen.name in env.world.obstacles:
            z0, z1 = unseen.z
            what, loc = (
                f"obstacle {unseen.name!r} (heights {z0:g}–{z1:g} m)",
                ("obstacles", unseen.name),
            )
        else:
            what, loc = (
                f"the world's {unseen.name}",
                ("bounds", "z" if unseen.name != "walls" else "x"),
            )
        lo, hi = (", ".join(f"{v:g}" for v in c) for c in (vg.lower, vg.upper))
        notes.append(
            Diagnostic(
                severity=Severity.WARNING,
                message=(
                    f"{what} may lie outside what the arm's maps can see: {unseen.why} "
                    f"(resources.Manip.voxels: [{lo}]–[{hi}] m in the arm's base frame); "
                    "the arm is not kept clear of it there"
                ),
                span=env.world.span_of(*loc) or env.world.span_of(loc[0]),
                hint="drop the voxels box's lower and upper (the map is then sized from the "
                "arm's reach), or widen them",
            )
        )
    return notes


def bind(
    policy: ast.Policy, mode: Mode | None = None, *, cache: dict[object, Any] | None = None
) -> BoundPolicy:
    """Bind a parsed policy; :class:`CheckError` with every diagnostic if a check fails.

    ``mode`` overrides the policy's ``option subject_to``. ``cache`` is the binding's
    cache of what depends only on the robot and the world (the base's map, the arm's
    lookup tables, the arm's workspace); a caller that binds again for the same robot
    and world may pass the same dict to reuse them (a fresh one by default).
    """
    from cbdsl.robot.catalog import load_robot

    diags, ctx = check_context(policy)
    errors = [d for d in diags if d.severity is Severity.ERROR]
    if errors:
        raise CheckError.from_diagnostics(errors)
    assert ctx is not None  # the checks above passed
    try:
        robot = load_robot(str(ctx.robot.path))
    except CbdslError as exc:
        decl = next(s for s in policy.statements if isinstance(s, ast.RobotDecl))
        raise BindingError.from_diagnostics(
            [d if d.span else d.model_copy(update={"span": decl.span}) for d in exc.diagnostics]
        ) from None
    # the mode the run will use (a command line's --subject-to over the policy's option)
    options = dataclasses.replace(ctx.options, mode=mode or ctx.options.mode)
    env = BindEnv(robot, ctx.world, options, cache={} if cache is None else cache)
    steps = []
    for expr, settings in zip(top_level_steps(ctx.main), _step_settings(ctx.main), strict=True):
        steps.append(
            BoundStep(
                tree=_node(expr, env, ()),
                label=format_expression(expr),
                span=expr.span,
                timeout=settings.get("timeout", options.timeout),
                retries=settings.get("retries"),  # type: ignore[arg-type]
            )
        )
    links = [Link.THEN]
    if isinstance(ctx.main, ast.Sequence):
        links += [Link.RETRY if lk.op is ast.SeqOp.RETRY else Link.THEN for lk in ctx.main.links]
    env.notes.extend(_unseen_notes(env))
    env.notes.extend(_coarse_arm_notes(env, ctx.main))
    manip = robot.find_resource("Manip")
    ee = manip.ee if manip is not None else None
    return BoundPolicy(
        steps=tuple(steps),
        links=tuple(links),
        mode=options.mode,
        retries=options.retries,
        actuation=actuation_of(robot),
        robot=robot.name,
        world=ctx.world.name,
        ee_position=(lambda q: robot.frame_position(q, ee)) if ee else None,
        limits=_limits(robot),
        robot_model=robot,
        world_model=ctx.world,
        notes=tuple(env.notes),
    )


def bind_file(path: str | Path, mode: Mode | None = None) -> BoundPolicy:
    """Read, parse and bind a policy file."""
    from cbdsl.source import read_source
    from cbdsl.syntax import parse_policy

    return bind(parse_policy(read_source(path), file=str(path)), mode=mode)
