"""A controller type: one element of the control basis, as one object.

A :class:`ControllerType` owns everything cbdsl knows about a type:

- its ``name`` (what an atom ``NAME^<R…>φ(…)`` writes) and ``description``;
- its arity: how many resources an atom binds (``min_resources``,
  ``max_resources``; the language's checker reports a wrong count);
- its ``keywords``, each with the check of its value (any other keyword is
  reported with these as the valid choices);
- ``check``: the static checks of an atom against the robot and world *files*
  (what ``cbdsl check`` says; no Pinocchio, no numba), which also tell the
  structure checks the dimension of the atom's task;
- ``build``: how a checked atom becomes a
  :class:`~cbdsl.controllers.controller.Controller` when a policy is bound.

:func:`cbdsl.syntax.registry.register_controller` makes a type known; a package
can instead declare it as an entry point in the group ``cbdsl.controllers``
(``docs/controllers.md``). The built-in H, M and G are defined the same way
(:mod:`cbdsl.binding.builtin`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

from cbdsl.binding.factories import BindEnv
from cbdsl.controllers.controller import Controller
from cbdsl.errors import BindingError, CbdslError, Diagnostic, Severity
from cbdsl.robot.description import DescriptionFile, ResourceSpec
from cbdsl.source import Span
from cbdsl.syntax import ast
from cbdsl.syntax.registry import controller_type, controller_type_names, is_name
from cbdsl.world.world import World

__all__ = [
    "AtomSite",
    "ControllerType",
    "KeywordCheck",
    "Task",
    "at_span",
    "build_atom",
    "name_keyword",
    "number_keyword",
    "type_of",
]


@dataclass(frozen=True)
class Task:
    """What the structure checks learn of an atom's task.

    ``dims`` is the task's dimension and ``coords`` the control coordinates it
    constrains (for the warning about a subordinate left no dimensions);
    ``grid`` names the resource whose C-space grid the controller relaxes (for
    the memory budget), if any.
    """

    dims: int
    coords: frozenset[str]
    grid: str | None = None


def at_span(exc: CbdslError, span: Span | None) -> list[Diagnostic]:
    """The error's diagnostics; those without a position are placed at ``span``."""
    return [
        d if d.span is not None else d.model_copy(update={"span": span}) for d in exc.diagnostics
    ]


@dataclass(frozen=True)
class AtomSite:
    """What a type's checks see of one atom, and where they report.

    ``resources`` are the canonical names of the resources the atom binds (in
    its order, aliases resolved), ``specs`` their entries in the robot file and
    ``outputs`` the control coordinates they actuate; ``label`` is how messages
    name the atom (``H^<Base>``).
    """

    atom: ast.Controller
    label: str
    robot: DescriptionFile
    robot_name: str
    world: World
    resources: tuple[str, ...]
    specs: tuple[ResourceSpec, ...]
    outputs: frozenset[str]
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def kinds(self) -> tuple[str, ...]:
        """The bound resources' kinds (``base``, ``arm``, ``gripper``), in order."""
        return tuple(s.kind for s in self.specs)

    def error(
        self,
        message: str,
        span: Span | None,
        *,
        choices: Iterable[str] = (),
        hint: str | None = None,
        expected: Iterable[str] = (),
    ) -> None:
        """Report an error at ``span``."""
        self.diagnostics.append(
            Diagnostic(
                message=message,
                span=span,
                choices=tuple(choices),
                hint=hint,
                expected=tuple(expected),
            )
        )

    def warning(self, message: str, span: Span | None, *, hint: str | None = None) -> None:
        """Report a warning at ``span``."""
        self.diagnostics.append(
            Diagnostic(severity=Severity.WARNING, message=message, span=span, hint=hint)
        )

    def report(self, exc: CbdslError, span: Span | None) -> None:
        """Report what ``exc`` says, placed at ``span`` where it has no position."""
        self.diagnostics.extend(at_span(exc, span))


#: The check of one keyword's value: reports through the site.
KeywordCheck = Callable[[ast.Keyword, AtomSite], None]


def _any_atom(site: AtomSite) -> Task:
    """The default check: any resources, and a one-dimensional task over their outputs."""
    return Task(1, site.outputs)


@dataclass(frozen=True, eq=False)
class ControllerType:
    """One controller type: name, arity, keywords, static checks and build (see module).

    Two types are equal only when they are the same object (``eq=False``).
    """

    name: str
    description: str
    #: the atom and the binding environment → the controller instance
    build: Callable[[ast.Controller, BindEnv], Controller]
    #: the atom's resources and arguments against the files; ``None`` stops its checks
    check: Callable[[AtomSite], Task | None] = _any_atom
    keywords: Mapping[str, KeywordCheck] = field(default_factory=dict)
    min_resources: int = 1
    max_resources: int | None = None

    def __post_init__(self) -> None:
        if not is_name(self.name):
            raise ValueError(f"controller type {self.name!r} is not a name the grammar accepts")
        if self.min_resources < 1:
            raise ValueError("min_resources must be at least 1")
        if self.max_resources is not None and self.max_resources < self.min_resources:
            raise ValueError("max_resources must be at least min_resources")
        for key in self.keywords:
            if not is_name(key):
                raise ValueError(f"keyword {key!r} is not a name the grammar accepts")

    def resource_count(self) -> str:
        """``"exactly one resource"``, ``"one or more resources"``, … for messages."""
        lo, hi = self.min_resources, self.max_resources
        count = {1: "one", 2: "two", 3: "three"}
        if hi == lo:
            return f"exactly {count.get(lo, str(lo))} resource{'s' if lo > 1 else ''}"
        if hi is None:
            return f"{count.get(lo, str(lo))} or more resources"
        return f"{lo} to {hi} resources"

    def binds(self, count: int) -> bool:
        """Whether an atom of this type may bind ``count`` resources."""
        return self.min_resources <= count and (
            self.max_resources is None or count <= self.max_resources
        )

    def check_atom(self, site: AtomSite) -> Task | None:
        """The type's checks, then each keyword's: known, with a valid value."""
        task = self.check(site)
        if task is None:
            return None
        for k in site.atom.kwargs:
            rule = self.keywords.get(k.name.text)
            if rule is None:
                site.error(
                    f"{site.label}: unknown keyword {k.name.text!r}",
                    k.name.span,
                    choices=tuple(self.keywords),
                )
            else:
                rule(k, site)
        return task


def type_of(atom: ast.Controller) -> ControllerType:
    """The :class:`ControllerType` an atom names; :class:`BindingError` at its type if none."""
    try:
        kind = controller_type(atom.type.text)
    except CbdslError as exc:
        raise BindingError.from_diagnostics(at_span(exc, atom.type.span)) from None
    if not isinstance(kind, ControllerType):
        raise BindingError(
            f"no controller is registered for type {atom.type.text!r}",
            span=atom.type.span,
            choices=controller_type_names(),
        )
    return kind


def build_atom(atom: ast.Controller, env: BindEnv) -> Controller:
    """The controller an atom's type builds from it."""
    return type_of(atom).build(atom, env)


def number_keyword(message: str, valid: Callable[[float], bool]) -> KeywordCheck:
    """A keyword taking a number that ``valid`` accepts; else ``message`` at the value."""

    def check(k: ast.Keyword, site: AtomSite) -> None:
        if not isinstance(k.value, ast.Number) or not valid(k.value.value):
            site.error(message, k.value.span)

    return check


def name_keyword(message: str, choices: tuple[str, ...] = ()) -> KeywordCheck:
    """A keyword taking a name (one of ``choices`` when given); else ``message`` at the value."""

    def check(k: ast.Keyword, site: AtomSite) -> None:
        if not isinstance(k.value, ast.Name) or (choices and k.value.text not in choices):
            site.error(message, k.value.span, choices=choices)

    return check
