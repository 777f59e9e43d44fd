"""Controller types by name: how an atom ``TYPE^<R…>φ(args)`` becomes a controller instance.

The grammar's TYPE names a factory registered here. A factory receives the atom
(with its spans) and the :class:`BindEnv` (robot model, world, options, shared
caches, and the atoms that dominate this one) and returns a
:class:`~cbdsl.controllers.controller.Controller`, raising
:class:`~cbdsl.errors.BindingError` at the atom's span for anything the
file-level checks could not see. :func:`register_controller` adds a type to
both this table and the language's name table, so ``cbdsl check`` knows it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from cbdsl.binding.checks import PolicyOptions
from cbdsl.controllers.controller import Controller
from cbdsl.errors import BindingError, Diagnostic
from cbdsl.syntax import ast
from cbdsl.syntax.formatter import format_expression
from cbdsl.syntax.registry import register_controller_type

__all__ = [
    "BindEnv",
    "Factory",
    "attach_factory",
    "factory_for",
    "keyword",
    "label_of",
    "register_controller",
    "resource_names",
]


@dataclass
class BindEnv:
    """What a factory may use: the robot model, the world, options and shared caches."""

    robot: Any  # cbdsl.robot.model.RobotModel (imported lazily: Pinocchio)
    world: Any  # cbdsl.world.world.World
    options: PolicyOptions
    dominants: tuple[ast.Controller, ...] = ()
    cache: dict[object, Any] = field(default_factory=dict)
    #: what binding found worth saying that is not an error (notes, warnings), in order
    notes: list[Diagnostic] = field(default_factory=list)


Factory = Callable[[ast.Controller, BindEnv], Controller]

_FACTORIES: dict[str, Factory] = {}


def register_controller(
    name: str,
    factory: Factory,
    description: str,
    *,
    min_resources: int = 1,
    max_resources: int | None = None,
    replace: bool = False,
) -> None:
    """Make ``name`` a controller type: the checker accepts it and binding builds it."""
    if name in _FACTORIES and not replace:
        raise ValueError(f"controller type {name!r} is already registered")
    register_controller_type(
        name,
        description,
        min_resources=min_resources,
        max_resources=max_resources,
        replace=True,
    )
    _FACTORIES[name] = factory


def attach_factory(name: str, factory: Factory) -> None:
    """Give a type the language already knows (the builtins H, M, G) its factory."""
    from cbdsl.syntax.registry import controller_type

    if controller_type(name) is None:
        raise ValueError(f"{name!r} is not a known controller type; use register_controller")
    _FACTORIES[name] = factory


def factory_for(atom: ast.Controller) -> Factory:
    _builtins()
    hit = _FACTORIES.get(atom.type.text)
    if hit is None:
        raise BindingError(
            f"no controller is registered for type {atom.type.text!r}",
            span=atom.type.span,
            choices=tuple(sorted(_FACTORIES)),
        )
    return hit


def label_of(atom: ast.Controller) -> str:
    """The atom as the formatter writes it, for logs and messages."""
    return format_expression(atom)


def resource_names(atom: ast.Controller, env: BindEnv) -> tuple[str, ...]:
    """The canonical names of the atom's resources (aliases resolved)."""
    return tuple(env.robot.resource(r.text).name for r in atom.resources)


def keyword(atom: ast.Controller, name: str) -> ast.Keyword | None:
    return next((k for k in atom.kwargs if k.name.text == name), None)


def _builtins() -> None:
    if _FACTORIES:
        return
    from cbdsl.binding import builtin

    builtin.register_builtins()
