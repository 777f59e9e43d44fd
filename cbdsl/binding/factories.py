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
from typing import Any

from cbdsl.binding.options import PolicyOptions
from cbdsl.errors import Diagnostic
from cbdsl.syntax import ast
from cbdsl.syntax.formatter import format_expression

__all__ = ["BindEnv", "keyword", "label_of", "resource_names"]


@dataclass
class BindEnv:
    """What a build may use: the robot model, the world, options and shared caches."""

    robot: Any  # cbdsl.robot.model.RobotModel (imported lazily: Pinocchio)
    world: Any  # cbdsl.world.world.World
    options: PolicyOptions
    dominants: tuple[ast.Controller, ...] = ()
    cache: dict[object, Any] = field(default_factory=dict)
    #: what binding found worth saying that is not an error (notes, warnings), in order
    notes: list[Diagnostic] = field(default_factory=list)


def label_of(atom: ast.Controller) -> str:
    """The atom as the formatter writes it, for logs and messages."""
    return format_expression(atom)


def resource_names(atom: ast.Controller, env: BindEnv) -> tuple[str, ...]:
    """The canonical names of the atom's resources (aliases resolved)."""
    return tuple(env.robot.resource(r.text).name for r in atom.resources)


def keyword(atom: ast.Controller, name: str) -> ast.Keyword | None:
    """The atom's keyword argument ``name``, or ``None``."""
    return next((k for k in atom.kwargs if k.name.text == name), None)
