"""The built-in controller types: H (harmonic), M (manipulability) and G (gripper).

Each is one :class:`~cbdsl.binding.controller_type.ControllerType`, defined as
a package would define its own. Importing this module registers the three;
:mod:`cbdsl.syntax.registry` imports it the first time a type is looked up.

The builds import their controllers when called (the ``import`` inside each
build): Pinocchio and numba stay out of ``cbdsl check``, which runs the checks.
"""

from __future__ import annotations

import math

from cbdsl.binding.binder import limit_margins
from cbdsl.binding.checks import check_posture
from cbdsl.binding.controller_type import (
    AtomSite,
    ControllerType,
    Task,
    name_keyword,
    number_keyword,
)
from cbdsl.binding.factories import (
    BindEnv,
    keyword,
    keyword_name,
    keyword_number,
    label_of,
    name_argument,
    resource_names,
)
from cbdsl.controllers.controller import Controller
from cbdsl.errors import BindingError, CbdslError
from cbdsl.syntax import ast
from cbdsl.syntax.registry import register_controller
from cbdsl.world.targets import (
    APPROACH_DIRECTIONS,
    BaseTarget,
    LineTarget,
    PointTarget,
    PostureTarget,
)

__all__ = ["GRIPPER", "HARMONIC", "MANIPULABILITY"]


def _value_text(v: ast.Value) -> str:
    return v.text if isinstance(v, ast.Name) else repr(v.value)


# --------------------------------------------------------------------------- H


def _check_h(site: AtomSite) -> Task | None:
    """One resource with a C-space grid (not the gripper), and at most one goal in the world."""
    if site.kinds[0] == "gripper":
        site.error(
            f"{site.label}: the gripper has no C-space grid",
            site.atom.resources[0].span,
            hint="bind H to Base or Manip; the gripper takes G",
        )
        return None
    dims, coords = _check_h_goal(site)
    return Task(dims, coords, grid=site.resources[0])


def _target_or_none(site: AtomSite, name: str):
    try:
        return site.world.target(name)
    except CbdslError:
        return None


def _check_h_goal(site: AtomSite) -> tuple[int, frozenset[str]]:
    """The goal argument of an H atom; returns the task's (dimension, coordinates)."""
    atom, label, outputs, world = site.atom, site.label, site.outputs, site.world
    if len(atom.args) > 1:
        site.error(f"{label}: H takes at most one goal", atom.args[1].span)
    if not atom.args:
        return len(outputs), outputs  # no goal: keeps clear of obstacles in its own space
    goal = atom.args[0]
    if not isinstance(goal, ast.Name):
        site.error(
            f"{label}: the goal is a target named in the world, not {_value_text(goal)}",
            goal.span,
            choices=world.names,
        )
        return 1, outputs
    try:
        target = world.target(goal.text, span=goal.span)
    except CbdslError as exc:
        site.report(exc, goal.span)
        return 1, outputs
    targets = {n: _target_or_none(site, n) for n in world.names}
    if site.kinds[0] == "base":
        if not isinstance(target, BaseTarget):
            site.error(
                f"{label}: target {goal.text!r} is not a base position; H^<Base> needs one",
                goal.span,
                choices=tuple(n for n, t in targets.items() if isinstance(t, BaseTarget)),
            )
        return 2, frozenset({"x", "y"})
    if isinstance(target, BaseTarget):
        site.error(
            f"{label}: target {goal.text!r} is a base position; an arm "
            "controller needs an end-effector target or a posture",
            goal.span,
            choices=tuple(
                n for n, t in targets.items() if not isinstance(t, (BaseTarget, type(None)))
            ),
        )
        return 1, outputs
    if isinstance(target, PostureTarget):
        check_posture(
            goal.text, target, site.specs[0], site.robot_name, world, site.diagnostics, goal.span
        )
        return len(outputs), outputs
    coords = outputs | {"x", "y", "theta"}
    if isinstance(target, LineTarget):
        return 2, coords
    if isinstance(target, PointTarget):
        approach = target.approach is not None or keyword(atom, "approach") is not None
        return (5 if approach else 3), coords  # an approach axis holds two more
    return 0, coords  # a region holds nothing until the hand leaves it


def _check_approach(k: ast.Keyword, site: AtomSite) -> None:
    """``approach=NAME`` on an arm H whose goal is a point; NAME a named direction."""
    if site.kinds[0] != "arm":
        site.error(
            f"{site.label}: approach= says how the hand comes in; it applies to an arm's H", k.span
        )
        return
    if not isinstance(k.value, ast.Name) or k.value.text not in APPROACH_DIRECTIONS:
        site.error(
            "approach= takes a direction's name (world frame: x east, y north, z up)",
            k.value.span,
            choices=tuple(APPROACH_DIRECTIONS),
        )
        return
    goal = site.atom.args[0] if site.atom.args else None
    if not isinstance(goal, ast.Name):
        return  # no goal, or not a name: the goal's own check says so
    target = _target_or_none(site, goal.text)
    if target is not None and not isinstance(target, PointTarget):
        site.error(
            f"{site.label}: approach= applies to a point target; {goal.text!r} is a {target.kind}",
            k.span,
        )


def _check_approach_tolerance(k: ast.Keyword, site: AtomSite) -> None:
    if not isinstance(k.value, ast.Number) or not 0.0 < k.value.value <= 90.0:
        site.error("approach_tolerance= takes an angle in (0, 90] [deg]", k.value.span)
        return
    goal = site.atom.args[0] if site.atom.args else None
    target = _target_or_none(site, goal.text) if isinstance(goal, ast.Name) else None
    has_axis = keyword(site.atom, "approach") is not None or (
        isinstance(target, PointTarget) and target.approach is not None
    )
    if not has_axis:
        site.error(
            f"{site.label}: approach_tolerance= needs an approach: approach=NAME here, or "
            "approach = [x, y, z] on the point in the world file",
            k.span,
        )


def _check_hold(k: ast.Keyword, site: AtomSite) -> None:
    if site.kinds[0] != "base":
        site.error(
            f"{site.label}: hold= redirects a base controller's output "
            "through the arm; it applies to H^<Base>",
            k.span,
        )
    elif not isinstance(k.value, ast.Name):
        site.error("hold= takes a frame name, e.g. hold=ee", k.value.span)


def build_h(atom: ast.Controller, env: BindEnv) -> Controller:
    from cbdsl.binding.harmonic import build_harmonic  # numba: loaded when a policy is bound

    return build_harmonic(atom, env)


HARMONIC = ControllerType(
    name="H",
    description="harmonic-function motion control: descend a Laplace potential relaxed on the "
    "resource's configuration-space grid (goals 0, obstacles 1)",
    min_resources=1,
    max_resources=1,
    check=_check_h,
    keywords={
        "approach": _check_approach,
        "approach_tolerance": _check_approach_tolerance,
        "hold": _check_hold,
        "tolerance": number_keyword("tolerance= takes a positive distance [m]", lambda v: v > 0),
    },
    build=build_h,
)


# --------------------------------------------------------------------------- M


def _check_m(site: AtomSite) -> Task | None:
    """An arm among the resources, no gripper, and no goal."""
    kinds = site.kinds
    if "arm" not in kinds:
        what = "the base alone" if kinds == ("base",) else "it"
        site.error(
            f"{site.label}: {what} has no articulated Jacobian; M needs an arm "
            "resource (e.g. M^<Manip>φ or M^<Base,Manip>φ)",
            site.atom.span,
        )
        return None
    if "gripper" in kinds:
        site.error(f"{site.label}: the gripper has no Jacobian to condition", site.atom.span)
        return None
    for v in site.atom.args:
        site.error(f"{site.label}: M takes no goal", v.span)
    return Task(1, site.outputs)


def build_m(atom: ast.Controller, env: BindEnv) -> Controller:
    from cbdsl.controllers.manipulability import ManipulabilityController  # Pinocchio

    frame = keyword_name(atom, "frame") or env.robot.manip.ee
    if frame is None:
        raise BindingError(f"{label_of(atom)}: the arm has no end-effector frame", span=atom.span)
    return ManipulabilityController(env.robot, resource_names(atom, env), label_of(atom), frame)


MANIPULABILITY = ControllerType(
    name="M",
    description="kinematic conditioning: ascend the manipulability w = sqrt(det(J J^T)) "
    "of the bound resources",
    min_resources=1,
    check=_check_m,
    keywords={"frame": name_keyword("frame= takes a frame name, e.g. frame=ee")},
    build=build_m,
)


# --------------------------------------------------------------------------- G

_ACTIONS = ("open", "close")


def _check_g(site: AtomSite) -> Task | None:
    """The gripper, and one action: open or close."""
    atom, label = site.atom, site.label
    if site.kinds != ("gripper",):
        site.error(
            f"{label}: a gripper controller binds the gripper",
            atom.span,
            choices=tuple(
                n for n, k in zip(site.resources, site.kinds, strict=True) if k == "gripper"
            ),
        )
        return None
    if (
        len(atom.args) != 1
        or not isinstance(atom.args[0], ast.Name)
        or atom.args[0].text not in _ACTIONS
    ):
        where = atom.args[0].span if atom.args else atom.span
        site.error(f"{label}: G takes one action, open or close", where, choices=_ACTIONS)
    return Task(1, site.outputs)


def _check_width(k: ast.Keyword, site: AtomSite) -> None:
    lo, hi = site.specs[0].opening or (0.0, math.inf)
    if not isinstance(k.value, ast.Number) or not lo <= k.value.value <= hi:
        site.error(f"width= takes an opening within [{lo:g}, {hi:g}] m", k.value.span)


def build_g(atom: ast.Controller, env: BindEnv) -> Controller:
    from cbdsl.controllers.gripper import GripperController  # Pinocchio

    expect = keyword_name(atom, "expect")
    g = env.robot.gripper
    return GripperController(
        env.robot,
        "open" if name_argument(atom, 0) == "open" else "close",
        label_of(atom),
        width=keyword_number(atom, "width"),
        expect_grasp=None if expect is None else expect == "object",
        inset=float(limit_margins(g.lower, g.upper)[0]) if g is not None else 0.0,
    )


GRIPPER = ControllerType(
    name="G",
    description="gripper control: open or close the gripper's jaws",
    min_resources=1,
    max_resources=1,
    check=_check_g,
    keywords={
        "width": _check_width,
        "expect": name_keyword("expect= takes object or none", ("object", "none")),
    },
    build=build_g,
)


for _kind in (HARMONIC, MANIPULABILITY, GRIPPER):
    register_controller(_kind)
