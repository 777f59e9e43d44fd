"""Building H atoms: ``H^<Base>φ(B)``, ``H^<Manip>φ(line)``, ``H^<Manip>φ(stow)``, ``H^<Manip>φ``.

The base's map and the arm's lookup tables are built once per binding and
shared through the environment's cache (the lookup tables are also cached on
disk, keyed by the robot and the grid). Checks that need the maps happen here,
at the atom's span, before the first tick: a base goal whose cell is cut off
from the start, a hand target that no arm configuration reaches from anywhere
the base can go (:mod:`cbdsl.cspace.reach`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cbdsl.binding.factories import (
    BindEnv,
    goal_of,
    keyword,
    keyword_name,
    keyword_number,
    label_of,
    name_argument,
)
from cbdsl.controllers.constrained import HoldFrame
from cbdsl.controllers.controller import Controller
from cbdsl.controllers.harmonic import CSpaceMap, HarmonicController
from cbdsl.controllers.harmonic_maps import ArmCSpace, BaseCSpace, line_projector
from cbdsl.errors import BindingError, Diagnostic, Severity
from cbdsl.fields.field import HarmonicField
from cbdsl.syntax import ast
from cbdsl.world.targets import BaseTarget, LineTarget, PointTarget, PostureTarget

if TYPE_CHECKING:
    from cbdsl.robot.description import BaseSpec
    from cbdsl.robot.model import RobotModel
    from cbdsl.robot.resource import Resource

__all__ = ["BASE_SPEED_FRACTION", "CarriedArm", "build_harmonic", "hold_projector"]

#: The far regime's nominal speed as a fraction of the resource's velocity limits.
BASE_SPEED_FRACTION = 0.4
ARM_SPEED_FRACTION = 0.5


def _mobile_base(robot: RobotModel) -> tuple[Resource, BaseSpec, tuple[int, int]]:
    """The base's resource, its description and its grid's (x, y) cells (an ``H^<Base>``
    atom's checks ensured all three)."""
    resource, spec = robot.base_resource, robot.base
    if resource is None or spec is None or resource.grid_cells is None:
        raise BindingError(f"robot {robot.name} has no mobile base with a C-space grid")
    nx, ny = resource.grid_cells
    return resource, spec, (nx, ny)


def _base_map(env: BindEnv):
    """The base's map on the coarsest grid that resolves the way to the world's base targets
    (:mod:`cbdsl.cspace.base_resolution`); a note says when it is finer than the robot's."""
    from cbdsl.cspace.base_resolution import choose_base_map

    key = ("base_map",)
    if key not in env.cache:
        _, spec, cells = _mobile_base(env.robot)
        chosen = choose_base_map(env.world, spec.swing_radius, spec.height, cells)
        if chosen.refined:
            grid = chosen.bmap.grid
            env.notes.append(
                Diagnostic(
                    severity=Severity.NOTE,
                    message=(
                        f"the base grid is refined from {cells[0]} × {cells[1]} to "
                        f"{grid.cells[0]} × {grid.cells[1]} cells "
                        f"({float(max(grid.spacing)):.3f} m): the robot's grid leaves no "
                        "corridor three cells wide on the way from the start to "
                        + ", ".join(repr(n) for n in chosen.coarse_unresolved)
                    ),
                    span=env.world.span_of("targets", chosen.coarse_unresolved[0], "base"),
                )
            )
        env.cache[key] = chosen.bmap
    return env.cache[key]


def _lookup(env: BindEnv):
    from cbdsl.cspace.arm import ArmLookup

    key = ("arm_lookup",)
    if key not in env.cache:
        env.cache[key] = ArmLookup.build(env.robot)
    return env.cache[key]


def _target(atom: ast.Controller, env: BindEnv):
    return goal_of(atom, env.world)


def _tolerance(atom: ast.Controller) -> float | None:
    return keyword_number(atom, "tolerance")


def _dominant_arm_goals(env: BindEnv):
    """``(name, target)`` of the arm H controllers this atom is subject to, nearest first."""
    for dom in env.dominants:
        if dom.type.text != "H" or not dom.args:
            continue
        if env.robot.resource(dom.resources[0].text).kind == "arm":
            yield name_argument(dom, 0), goal_of(dom, env.world)


def _dominant_arm_targets(env: BindEnv):
    """The world targets of the arm H controllers this atom is subject to, nearest first."""
    return (target for _, target in _dominant_arm_goals(env))


def hold_projector(env: BindEnv):
    """The goal manifold ``hold=`` keeps the hand on: that of a dominant arm H's target."""
    for target in _dominant_arm_targets(env):
        if isinstance(target, LineTarget):
            return line_projector(target)
        if isinstance(target, PointTarget):
            return None  # P = I: the hand stays put
    return None


def _held_approach(env: BindEnv) -> str | None:
    """The frame the hand's approach axis starts from when ``hold=`` keeps a dominant
    point's approach too (:mod:`cbdsl.cspace.approach`), else ``None``."""
    from cbdsl.cspace.approach import approach_from

    for target in _dominant_arm_targets(env):
        if isinstance(target, PointTarget) and target.approach is not None:
            lookup = _lookup(env)
            return lookup.point_names[approach_from(lookup)]
        return None
    return None


def _held_posture(env: BindEnv) -> tuple[str, np.ndarray] | None:
    """The name and joints [rad] of the posture a dominant ``H^<Manip>φ(posture)`` holds
    while this base moves, or ``None``."""
    for name, target in _dominant_arm_goals(env):
        if isinstance(target, PostureTarget):
            return name, np.asarray(target.joints(env.robot.name), dtype=float)
    return None


@dataclass(frozen=True)
class CarriedArm:
    """An arm held in one posture while the base carries it: how far it sticks out.

    ``posture`` is the held posture's name, ``reach`` [m] the links' greatest
    horizontal distance from the base's centre (their radius included), ``z_range``
    [m] the heights they span, ``cells`` the base cells where that arm could meet an
    obstacle (:func:`~cbdsl.cspace.base.carried_arm_obstacles`).
    """

    posture: str
    reach: float
    z_range: tuple[float, float]
    cells: np.ndarray


def _carried_arm(env: BindEnv, bmap) -> CarriedArm | None:
    """The arm a dominant posture holds while this base moves (cached per binding)."""
    from cbdsl.cspace.base import carried_arm_obstacles

    held = _held_posture(env)
    robot = env.robot
    if held is None or robot.base is None or robot.find_resource("Manip") is None:
        return None
    name, posture = held
    key = ("carrying", tuple(np.round(posture, 9)))
    if key not in env.cache:
        q = robot.configuration(base=[0.0, 0.0, 0.0], arm=posture)
        seg = robot.link_segments(q).reshape(-1, 3)
        radius = float(robot.link_radii.max()) if len(robot.link_radii) else 0.0
        reach = float(np.hypot(seg[:, 0], seg[:, 1]).max()) + radius
        z_range = (float(seg[:, 2].min()) - radius, float(seg[:, 2].max()) + radius)
        cells = carried_arm_obstacles(env.world, bmap.grid, reach, z_range)
        cells.flags.writeable = False
        env.cache[key] = CarriedArm(name, reach, z_range, cells)
    return env.cache[key]


def _carrying(env: BindEnv, bmap):
    """The base map, with the cells where the arm held in its dominant's posture would hit
    an obstacle (:func:`~cbdsl.cspace.base.carried_arm_obstacles`) marked too.

    A posture's potential does not change as the base carries the arm, so without
    this the base would plan under an overhanging shelf the held arm cannot pass.
    """
    from dataclasses import replace

    carried = _carried_arm(env, bmap)
    if carried is None:
        return bmap
    obstacles = np.asarray(bmap.obstacles) | carried.cells
    obstacles.flags.writeable = False
    return replace(bmap, obstacles=obstacles)


def _check_carried_goal(atom: ast.Controller, env: BindEnv, plain, target) -> None:
    """A base goal that only the carried arm's grown obstacles block fails here, saying so.

    The base's own map leaves the goal's cell free, but the arm held in a dominant
    posture would meet an obstacle there. The error is placed at the goal's
    argument, with notes at the target's and the obstacle's lines in the world file.
    """
    from cbdsl.geometry import polygon

    carried = _carried_arm(env, plain)
    point = np.asarray(target.position, dtype=float)
    if carried is None or not plain.grid.contains(point):
        return
    cell = plain.cell_of(point)
    if plain.obstacles[cell] or not carried.cells[cell]:
        return
    lo, hi = carried.z_range
    near = min(
        (
            (float(polygon.distance(ob.footprint, point)), ob_name, ob)
            for ob_name, ob in env.world.obstacles.items()
            if ob.z_min < hi and ob.z_max > lo
        ),
        key=lambda item: item[0],
    )
    d, ob_name, ob = near
    name = name_argument(atom, 0)
    message = (
        f"{label_of(atom)}: base target {name!r} at ({point[0]:g}, {point[1]:g}) is "
        f"unreachable with the arm held in posture {carried.posture!r}: the held arm reaches "
        f"{carried.reach:.2f} m from the base's centre at heights {lo:.2f}–{hi:.2f} m, and "
        f"obstacle {ob_name!r} (heights {ob.z_min:g}–{ob.z_max:g} m) is {d:.2f} m from the "
        "target, so the base may not stand there"
    )
    hint = (
        f"hold a posture that keeps the arm within {d:.2f} m of the base's centre or clear "
        f"of heights {ob.z_min:g}–{ob.z_max:g} m, or move the target at least "
        f"{carried.reach:.2f} m from {ob_name!r}"
    )
    diagnostics = [Diagnostic(message=message, span=atom.args[0].span, hint=hint)]
    for what, loc in (
        (f"base target {name!r}", ("targets", name)),
        (f"obstacle {ob_name!r}", ("obstacles", ob_name)),
    ):
        span = env.world.span_of(*loc)
        if span is not None:
            diagnostics.append(
                Diagnostic(severity=Severity.NOTE, message=f"{what} is defined here", span=span)
            )
    raise BindingError.from_diagnostics(diagnostics)


def _held_cartesian(env: BindEnv):
    """``(name, target)`` of the nearest dominant arm H with a Cartesian goal, or ``None``."""
    return next(
        ((n, t) for n, t in _dominant_arm_goals(env) if not isinstance(t, PostureTarget)), None
    )


def _holding(atom: ast.Controller, env: BindEnv, bmap, target, tolerance):
    """The base map for a base subject to an arm's Cartesian goal, and its goal cells.

    The base cells from which no arm configuration puts the hand on the dominant's
    target (:func:`~cbdsl.cspace.base.hold_cells`) become obstacles of this
    controller's map, so the base descends a field that is complete for the composed
    task: it plans round an obstacle on the side where the hand can keep its goal.
    When the base's own goal lies outside that region, the goal becomes the cells of
    the region nearest to it from which the hand holds without the region's slack
    (the arm cells' own hand positions): the base heads for the constrained
    equilibrium, and ◁ stops it where holding blocks it on the way; a note says so.
    When the start itself is outside the region (the hand cannot hold its goal from
    there yet), the plain map stays. Returns ``(map, goals, aim, soft)``: ``goals`` the
    goal cells or ``None`` (the target's own), ``aim`` (x, y) [m] the redirected goal's
    point (the nearest of those cells' centres), which the base's near regime closes on
    instead of the target's point, or ``None``; ``soft`` the cells the composition made
    obstacles (the base escapes back out of them), or ``None``.
    """
    from dataclasses import replace

    from cbdsl.cspace.base import connected_cells, hold_cells
    from cbdsl.cspace.reach import target_samples

    found = _held_cartesian(env)
    robot = env.robot
    if found is None or robot.base is None or robot.find_resource("Manip") is None:
        return bmap, None, None, None
    held_name, held = found
    name = name_argument(atom, 0)
    lookup = _lookup(env)
    tol = held.tolerance or 0.0
    profile = _workspace(env, lookup, tol, tol)
    samples = target_samples(held)
    hold = hold_cells(bmap.grid, profile, samples, 0.0)
    free = ~np.asarray(bmap.obstacles) & hold
    start = bmap.cell_of(np.asarray(env.world.start.base, dtype=float))
    region = connected_cells(free, start)
    if not region.any():
        return bmap, None, None, None
    soft = ~region & ~np.asarray(bmap.obstacles)
    soft.flags.writeable = False
    obstacles = soft | np.asarray(bmap.obstacles)
    obstacles.flags.writeable = False
    composed = replace(bmap, obstacles=obstacles)
    goals = bmap.goal_mask(target, tolerance)
    if (goals & region).any():
        return composed, goals & region, None, soft
    # the goal: of the region, the cells nearest the target from which the hand holds
    # without any of the region's slack (the cell centres' own hand positions, exactly)
    strict = hold_cells(bmap.grid, _workspace(env, lookup, 0.0, 0.0, exact=True), samples, 0.0)
    choice = region & strict if (region & strict).any() else region
    index = np.stack(np.meshgrid(*(np.arange(n) for n in bmap.grid.cells), indexing="ij"), -1)
    centres = bmap.grid.centre(index.reshape(-1, 2)).reshape(*bmap.grid.cells, 2)
    dist = np.where(choice, np.linalg.norm(centres - np.asarray(target.position), axis=-1), np.inf)
    near = dist <= dist.min() + 0.5 * float(np.linalg.norm(bmap.grid.spacing))
    best = centres[np.unravel_index(int(np.argmin(dist)), dist.shape)]
    env.notes.append(
        Diagnostic(
            severity=Severity.NOTE,
            message=(
                f"{label_of(atom)}: {name!r} lies where the hand cannot hold "
                f"{held_name!r}; the base heads for the nearest places that hold it, round "
                f"({best[0]:.2f}, {best[1]:.2f}), {float(dist.min()):.2f} m from "
                f"{name!r}, and stops where holding blocks it (a constrained "
                "equilibrium)"
            ),
            span=atom.args[0].span,
        )
    )
    return composed, near, best, soft


def _warn_search_without_hold(atom: ast.Controller, env: BindEnv) -> None:
    """In ``search`` mode a base subject to an arm's Cartesian goal, without ``hold=``, tries
    only its grid's neighbour moves, and each of them moves the held hand: a located warning
    that the base may never move (docs/semantics.md, *What a mode cannot guarantee*)."""
    from cbdsl.composition.tree import Mode

    if env.options.mode is not Mode.SEARCH or keyword(atom, "hold") is not None:
        return
    found = _held_cartesian(env)
    if found is None:
        return
    env.notes.append(
        Diagnostic(
            severity=Severity.WARNING,
            message=(
                f"{label_of(atom)}: in search mode the base tries only its grid's neighbour "
                f"moves, and each moves the hand that holds {found[0]!r}; the base may not "
                "move at all while the hand holds it"
            ),
            span=atom.span,
            hint="add hold=ee to carry the hand with the base, or use subject_to = projection",
        )
    )


def _build_base(atom: ast.Controller, env: BindEnv, target) -> Controller:
    robot = env.robot
    if not isinstance(target, BaseTarget):
        raise BindingError("H^<Base> needs a base position as its goal", span=atom.span)
    plain = _base_map(env)
    _check_carried_goal(atom, env, plain, target)
    _warn_search_without_hold(atom, env)
    composed = _holding(atom, env, _carrying(env, plain), target, _tolerance(atom))
    bmap, goals, aim, soft = composed
    origin = env.world.objects[target.follows].centre if target.follows else None
    cspace = BaseCSpace(
        robot,
        bmap,
        target,
        _tolerance(atom),
        goals=goals,
        follow_origin=origin,
        aim=aim,
        soft=soft,
    )
    field = HarmonicField(cspace.grid)
    field.set_masks(*cspace.masks(robot.neutral))
    report = field.relax(warm=False)
    start = np.asarray(env.world.start.base, dtype=float)
    reach = field.reachability(start)
    if not report.complete or not reach.reachable:
        why = reach.reason or report.reason
        raise BindingError(
            f"{label_of(atom)}: the base cannot reach {name_argument(atom, 0)!r} from the world's "
            f"start: {why}",
            span=atom.args[0].span,
        )
    base, spec, _ = _mobile_base(robot)
    outputs = np.asarray(base.indices)
    speed = np.full(len(outputs), BASE_SPEED_FRACTION * spec.max_linear_velocity)
    speed[2] = BASE_SPEED_FRACTION * spec.max_angular_velocity
    ctrl: Controller = HarmonicController(
        label_of(atom), cspace, field, outputs, speed, robot.nq, seeks_goal=True
    )
    hold, frame = keyword(atom, "hold"), keyword_name(atom, "hold")
    if hold is not None and frame is not None:
        try:
            ctrl = HoldFrame(
                ctrl,
                robot,
                frame,
                hold_projector(env),
                label=label_of(atom),
                approach_from=_held_approach(env),
            )
        except BindingError as exc:
            raise BindingError(
                exc.diagnostics[0].message, span=hold.value.span, choices=exc.diagnostics[0].choices
            ) from None
    return ctrl


def _workspace(env: BindEnv, lookup, grow_rho: float, grow_z: float, exact: bool = False):
    """The arm's (ρ, z) workspace profile, grown by the slacks [m] (cached per binding).

    ``exact``: the arm cells' own hand positions only, not grown by how far the hand
    moves within each cell.
    """
    from cbdsl.cspace.reach import WorkspaceProfile

    key = ("workspace", round(grow_rho, 4), round(grow_z, 4), exact)
    if key not in env.cache:
        mount = lookup.mount if lookup.mount is not None else np.eye(4)
        ee = np.asarray(lookup.ee_positions, dtype=float) @ mount[:3, :3].T + mount[:3, 3]
        reach = 0.0 if exact else np.asarray(lookup.cell_reach, dtype=float)
        env.cache[key] = WorkspaceProfile.from_positions(ee, reach, grow_rho, grow_z)
    return env.cache[key]


def _base_positions(env: BindEnv) -> tuple[np.ndarray, float]:
    """Where the base can stand [m] (free cells connected to the start), and the slack [m]."""
    from cbdsl.cspace.reach import reachable_base_positions

    start = np.asarray(env.world.start.base, dtype=float)
    if env.robot.base is None or env.robot.find_resource("Base") is None:
        return start[None, :2], 0.0
    bmap = _base_map(env)
    grid = bmap.grid
    index = np.stack(np.meshgrid(*(np.arange(n) for n in grid.cells), indexing="ij"), axis=-1)
    centres = grid.centre(index.reshape(-1, 2)).reshape(*grid.cells, 2)
    positions = reachable_base_positions(bmap.obstacles, centres, bmap.cell_of(start[:2]))
    return positions, 0.5 * float(np.linalg.norm(grid.spacing))


def _check_reach(atom: ast.Controller, env: BindEnv, target, lookup) -> None:
    """A hand target no arm configuration reaches from anywhere the base can go fails here.

    See :mod:`cbdsl.cspace.reach`: a necessary condition, with slack for the
    arm cells (each its own ``r_cell``), the base cells and the target's tolerance.
    """
    from cbdsl.cspace.reach import check_reach, target_samples

    if isinstance(target, PostureTarget) or target is None:
        return
    bases, base_slack = _base_positions(env)
    tol = target.tolerance or 0.0
    profile = _workspace(env, lookup, base_slack + tol, tol)
    verdict = check_reach(profile, target_samples(target), bases, 0.0)
    if verdict.reachable:
        _check_approach(atom, env, target, lookup)
        return
    name = name_argument(atom, 0)
    (lo, hi), (zlo, zhi) = verdict.heights, verdict.target_heights
    if zhi < lo or zlo > hi:
        why = (
            f"the hand reaches heights {lo:.3f}–{hi:.3f} m, the target is at {zlo:.3f}–{zhi:.3f} m"
        )
    else:
        near, far = verdict.radii or (0.0, 0.0)
        why = (
            f"at the target's height the hand reaches {near:.2f}–{far:.2f} m from the base's "
            f"centre, and the nearest place the base can stand is {verdict.nearest_base:.2f} m "
            "from the target"
        )
    raise BindingError(
        f"{label_of(atom)}: no arm configuration reaches {name!r} from anywhere the base can "
        f"go: {why}",
        span=atom.args[0].span,
        hint="move the target, or check the world's obstacles and the robot's arm",
    )


def _check_approach(atom: ast.Controller, env: BindEnv, target, lookup) -> None:
    """A point's ``approach`` that no arm configuration takes at the point's height fails
    here (:func:`~cbdsl.cspace.approach.approach_heights`: a necessary condition)."""
    from cbdsl.cspace.approach import approach_from, approach_heights

    if not isinstance(target, PointTarget):
        return
    approach, axis, angle = target.approach, target.approach_axis, target.approach_tolerance
    if approach is None or axis is None:
        return
    try:
        approach_from(lookup)
    except BindingError as exc:
        raise BindingError(exc.diagnostics[0].message, span=atom.args[0].span) from None
    z = float(target.point[2])
    tol = target.tolerance or 0.0
    floor, ceiling = env.world.bounds.z
    blocked = lookup.fixed_obstacle_cells(floor, ceiling)
    if approach_heights(lookup, z, tol, axis, angle, blocked):
        return
    a = ", ".join(f"{v:g}" for v in approach)
    raise BindingError(
        f"{label_of(atom)}: no arm configuration puts the hand at {name_argument(atom, 0)!r}'s "
        f"height ({z:g} m) coming in along ({a}) within {target.approach_tolerance_deg:g}°",
        span=atom.args[0].span,
        hint="widen approach_tolerance_deg, or choose an approach the arm can take there",
    )


def _build_arm(atom: ast.Controller, env: BindEnv, target) -> Controller:
    robot = env.robot
    if isinstance(target, BaseTarget):
        raise BindingError("an arm H needs a hand target or a posture", span=atom.span)
    lookup = _lookup(env)
    _check_reach(atom, env, target, lookup)
    cspace: CSpaceMap = ArmCSpace(robot, env.world, lookup, target, _tolerance(atom))
    field = HarmonicField(cspace.grid)
    outputs = np.asarray(robot.manip.indices)
    speed = ARM_SPEED_FRACTION * robot.velocity[outputs]
    return HarmonicController(
        label_of(atom), cspace, field, outputs, speed, robot.nq, seeks_goal=target is not None
    )


def build_harmonic(atom: ast.Controller, env: BindEnv) -> Controller:
    resource = env.robot.resource(atom.resources[0].text)
    target = _target(atom, env)
    if resource.kind == "base":
        return _build_base(atom, env, target)
    if resource.kind == "arm":
        return _build_arm(atom, env, target)
    raise BindingError(f"{label_of(atom)}: the gripper has no C-space grid", span=atom.span)
