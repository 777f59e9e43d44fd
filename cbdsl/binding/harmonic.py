"""Building H atoms: ``H^<Base>φ(B)``, ``H^<Manip>φ(line)``, ``H^<Manip>φ(stow)``, ``H^<Manip>φ``.

The base's map and the arm's lookup tables are built once per binding and
shared through the environment's cache (the lookup tables are also cached on
disk, keyed by the robot and the grid). Checks that need the maps happen here,
at the atom's span, before the first tick: a base goal whose cell is cut off
from the start, a hand target that no arm configuration reaches at any height.
"""

from __future__ import annotations

import numpy as np

from cbdsl.binding.factories import BindEnv, keyword, label_of
from cbdsl.controllers.constrained import HoldFrame
from cbdsl.controllers.controller import Controller
from cbdsl.controllers.harmonic import HarmonicController
from cbdsl.controllers.harmonic_maps import ArmCSpace, BaseCSpace, line_projector
from cbdsl.errors import BindingError
from cbdsl.fields.field import HarmonicField
from cbdsl.syntax import ast
from cbdsl.world.targets import BaseTarget, LineTarget, PointTarget, PostureTarget

__all__ = ["BASE_SPEED_FRACTION", "build_harmonic", "hold_projector"]

#: The far regime's nominal speed as a fraction of the resource's velocity limits.
BASE_SPEED_FRACTION = 0.4
ARM_SPEED_FRACTION = 0.5


def _base_map(env: BindEnv):
    from cbdsl.cspace.base import map_base

    key = ("base_map",)
    if key not in env.cache:
        robot = env.robot
        cells = tuple(robot.base_resource.grid_cells)
        env.cache[key] = map_base(env.world, robot.base.swing_radius, robot.base.height, cells)
    return env.cache[key]


def _lookup(env: BindEnv):
    from cbdsl.cspace.arm import ArmLookup

    key = ("arm_lookup",)
    if key not in env.cache:
        env.cache[key] = ArmLookup.build(env.robot)
    return env.cache[key]


def _target(atom: ast.Controller, env: BindEnv):
    if not atom.args:
        return None
    name = atom.args[0]
    return env.world.target(name.text, span=name.span)


def _tolerance(atom: ast.Controller) -> float | None:
    kw = keyword(atom, "tolerance")
    return float(kw.value.value) if kw is not None else None


def hold_projector(env: BindEnv):
    """The goal manifold ``hold=`` keeps the hand on: that of a dominant arm H's target."""
    for dom in env.dominants:
        if dom.type.text != "H" or not dom.args:
            continue
        if env.robot.resource(dom.resources[0].text).kind != "arm":
            continue
        target = env.world.target(dom.args[0].text)
        if isinstance(target, LineTarget):
            return line_projector(target)
        if isinstance(target, PointTarget):
            return None  # P = I: the hand stays put
    return None


def _build_base(atom: ast.Controller, env: BindEnv, target) -> Controller:
    robot = env.robot
    if not isinstance(target, BaseTarget):
        raise BindingError("H^<Base> needs a base position as its goal", span=atom.span)
    bmap = _base_map(env)
    cspace = BaseCSpace(robot, bmap, target, _tolerance(atom))
    field = HarmonicField(cspace.grid)
    field.set_masks(*cspace.masks(robot.neutral))
    report = field.relax(warm=False)
    start = np.asarray(env.world.start.base, dtype=float)
    reach = field.reachability(start)
    if not report.complete or not reach.reachable:
        why = reach.reason or report.reason
        raise BindingError(
            f"{label_of(atom)}: the base cannot reach {atom.args[0].text!r} from the world's "
            f"start: {why}",
            span=atom.args[0].span,
        )
    base = robot.base_resource
    outputs = np.asarray(base.indices)
    speed = np.full(len(outputs), BASE_SPEED_FRACTION * robot.base.max_linear_velocity)
    speed[2] = BASE_SPEED_FRACTION * robot.base.max_angular_velocity
    ctrl: Controller = HarmonicController(
        label_of(atom), cspace, field, outputs, speed, robot.nq, seeks_goal=True
    )
    hold = keyword(atom, "hold")
    if hold is not None:
        frame = hold.value.text
        try:
            ctrl = HoldFrame(ctrl, robot, frame, hold_projector(env), label=label_of(atom))
        except BindingError as exc:
            raise BindingError(
                exc.diagnostics[0].message, span=hold.value.span, choices=exc.diagnostics[0].choices
            ) from None
    return ctrl


def _check_height(atom: ast.Controller, env: BindEnv, target, lookup) -> None:
    """A hand target above or below everything the arm reaches at any joint angle fails."""
    if isinstance(target, PostureTarget) or target is None:
        return
    ee = lookup.ee_positions
    z_lo, z_hi = float(ee[..., 2].min()), float(ee[..., 2].max())
    mount_z = float(lookup.mount[2, 3]) if lookup.mount is not None else 0.0
    lo, hi = z_lo + mount_z, z_hi + mount_z
    zs = []
    if isinstance(target, LineTarget):
        zs = [target.start[2], target.end[2]]
    elif isinstance(target, PointTarget):
        zs = [target.point[2]]
    tol = target.tolerance or 0.0
    if zs and (max(zs) < lo - tol or min(zs) > hi + tol):
        raise BindingError(
            f"{label_of(atom)}: no arm configuration reaches {atom.args[0].text!r}: the hand "
            f"reaches heights {lo:.3f}–{hi:.3f} m, the target is at {min(zs):.3f}–{max(zs):.3f} m",
            span=atom.args[0].span,
        )


def _build_arm(atom: ast.Controller, env: BindEnv, target) -> Controller:
    robot = env.robot
    if isinstance(target, BaseTarget):
        raise BindingError("an arm H needs a hand target or a posture", span=atom.span)
    lookup = _lookup(env)
    _check_height(atom, env, target, lookup)
    cspace = ArmCSpace(robot, env.world, lookup, target, _tolerance(atom))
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
