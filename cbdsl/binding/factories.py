"""What a controller type's build receives, and small helpers builds share.

A type's build (:attr:`cbdsl.binding.controller_type.ControllerType.build`)
receives the atom (with its spans) and the :class:`BindEnv`: the robot model,
the world, the policy's options, shared caches, and the atoms that dominate
this one. It returns a :class:`~cbdsl.controllers.controller.Controller`,
raising :class:`~cbdsl.errors.BindingError` at the atom's span for anything the
file-level checks could not see.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

from cbdsl.binding.options import PolicyOptions
from cbdsl.errors import BindingError, Diagnostic
from cbdsl.syntax import ast
from cbdsl.syntax.formatter import format_expression

if TYPE_CHECKING:  # RobotModel imports Pinocchio: loaded only where a build runs
    from cbdsl.robot.model import RobotModel
    from cbdsl.world.targets import Target
    from cbdsl.world.world import World

__all__ = [
    "BindEnv",
    "goal_of",
    "keyword",
    "keyword_name",
    "keyword_number",
    "label_of",
    "name_argument",
    "resource_names",
]

_V = TypeVar("_V", ast.Name, ast.Number, ast.String)


@dataclass
class BindEnv:
    """What a build may use: the robot model, the world, options and shared caches."""

    robot: RobotModel
    world: World
    options: PolicyOptions
    dominants: tuple[ast.Controller, ...] = ()
    cache: dict[object, Any] = field(default_factory=dict)
    #: what binding found worth saying that is not an error (notes, warnings), in order
    notes: list[Diagnostic] = field(default_factory=list)


def label_of(atom: ast.Controller) -> str:
    """The atom as the formatter writes it, for logs and messages."""
    return format_expression(atom)


def goal_of(atom: ast.Controller, world: World) -> Target | None:
    """The world target an atom names as its goal, with the atom's ``approach=`` and
    ``approach_tolerance=`` keywords applied to a point (``None`` without a goal)."""
    from cbdsl.world.targets import PointTarget

    if not atom.args:
        return None
    name = _checked(atom.args[0], ast.Name, "a target's name")
    target = world.target(name.text, span=name.span)
    direction, tolerance = (
        keyword_name(atom, "approach"),
        keyword_number(atom, "approach_tolerance"),
    )
    if isinstance(target, PointTarget) and (direction is not None or tolerance is not None):
        if direction is None and target.approach is None:
            return target  # a tolerance without a direction: the checks said so
        return target.with_approach(direction, tolerance)
    return target


def resource_names(atom: ast.Controller, env: BindEnv) -> tuple[str, ...]:
    """The canonical names of the atom's resources (aliases resolved)."""
    return tuple(env.robot.resource(r.text).name for r in atom.resources)


def keyword(atom: ast.Controller, name: str) -> ast.Keyword | None:
    """The atom's keyword argument ``name``, or ``None``."""
    return next((k for k in atom.kwargs if k.name.text == name), None)


def _checked(value: ast.Value, kind: type[_V], what: str) -> _V:
    """``value`` if it is of ``kind`` (what the type's checks let through), else a located error."""
    if not isinstance(value, kind):
        raise BindingError(f"expected {what} here", span=value.span)
    return value


def name_argument(atom: ast.Controller, index: int) -> str:
    """The name written as the atom's argument ``index`` (its type's checks ensured one)."""
    if index >= len(atom.args):
        raise BindingError(f"{label_of(atom)}: expected an argument here", span=atom.span)
    return _checked(atom.args[index], ast.Name, "a name").text


def keyword_name(atom: ast.Controller, name: str) -> str | None:
    """The name a keyword argument gives (``frame=ee`` → ``"ee"``), or ``None`` without it."""
    k = keyword(atom, name)
    return None if k is None else _checked(k.value, ast.Name, f"a name after {name}=").text


def keyword_number(atom: ast.Controller, name: str) -> float | None:
    """The number a keyword argument gives, or ``None`` without it."""
    k = keyword(atom, name)
    return (
        None if k is None else float(_checked(k.value, ast.Number, f"a number after {name}=").value)
    )
