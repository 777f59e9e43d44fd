"""The names the language knows: controller types and σ/τ symbols.

A controller atom ``TYPE^<R…>φ[σ/τ]`` names its *type* (an element of the
control basis: ``H``, ``M``, ``G``, or one a package adds) and, optionally, the
symbols of its input (σ) and output (τ) resources in the thesis's notation
(θ, Θ, x, X, θg).

**Controller types.** A type is one object
(:class:`cbdsl.binding.controller_type.ControllerType`) that owns its name,
arity, keywords, static checks and build; the language needs only its
:class:`ControllerSignature` (name, description, how many resources an atom
binds). This table finds a type by name, importing what defines it only when a
name is first looked up, so that ``cbdsl fmt`` loads none and ``cbdsl check``
only what a policy uses:

1. types registered in this process (:func:`register_controller`);
2. the built-in H, M and G (:data:`BUILTIN_MODULE` registers them when imported);
3. installed packages' entry points in the group :data:`ENTRY_POINT_GROUP`
   (``cbdsl.controllers``): the entry point's name is the type's name, its
   object the :class:`~cbdsl.binding.controller_type.ControllerType`. They are
   listed (not imported) the first time a name is not found in 1 or 2.

**Symbols** have a Unicode name (canonical, what the AST holds) and one ASCII
spelling. The parser maps either to the canonical name, so the two notations
give identical trees; an optional subscript (``θ_i``, ``x_j``, ``theta_2``) is
kept apart in :attr:`cbdsl.syntax.ast.Symbol.index`.
"""

from __future__ import annotations

import importlib
import re
from importlib.metadata import EntryPoint, entry_points
from typing import Protocol

from pydantic import BaseModel, ConfigDict, model_validator

from cbdsl.errors import CbdslError

__all__ = [
    "BUILTIN_MODULE",
    "ControllerSignature",
    "ENTRY_POINT_GROUP",
    "SymbolInfo",
    "controller_type",
    "controller_type_names",
    "is_name",
    "register_controller",
    "register_symbol",
    "resolve_symbol",
    "symbol",
    "symbol_names",
    "symbol_spelling",
]

#: What the grammar accepts as a name (``NAME`` in ``grammar/cbdsl.lark``).
_NAME = re.compile(r"[^\W\d]\w*")


class ControllerSignature(Protocol):
    """What the language needs of a controller type: its name, and the resources an atom binds."""

    @property
    def name(self) -> str: ...

    @property
    def description(self) -> str: ...

    @property
    def min_resources(self) -> int: ...

    @property
    def max_resources(self) -> int | None: ...

    def resource_count(self) -> str:
        """``"exactly one resource"``, ``"one or more resources"``, … for messages."""
        ...


def is_name(text: str) -> bool:
    """Whether ``text`` is a name the grammar accepts (a type's or a symbol's spelling)."""
    return _NAME.fullmatch(text) is not None


class SymbolInfo(BaseModel):
    """A σ/τ symbol: its Unicode name, its ASCII spelling, other accepted spellings, meaning."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str
    ascii: str
    meaning: str
    aliases: tuple[str, ...] = ()

    @model_validator(mode="after")
    def _valid(self) -> SymbolInfo:
        for spelling in (self.name, self.ascii, *self.aliases):
            if not is_name(spelling):
                raise ValueError(f"symbol spelling {spelling!r} is not a name the grammar accepts")
        if not self.ascii.isascii():
            raise ValueError(f"the ASCII spelling of {self.name!r} must be ASCII")
        return self


#: the module that defines (and registers) the built-in types H, M and G
BUILTIN_MODULE = "cbdsl.binding.builtin"
#: the entry-point group through which an installed package provides controller types
ENTRY_POINT_GROUP = "cbdsl.controllers"

_CONTROLLER_TYPES: dict[str, ControllerSignature] = {}
_ENTRY_POINTS: dict[str, EntryPoint] | None = None
_builtins_loaded = False
_SYMBOLS: dict[str, SymbolInfo] = {}
#: every accepted spelling (Unicode, ASCII, aliases) → canonical name
_SPELLINGS: dict[str, str] = {}
#: Unicode subscript characters a symbol may end with instead of ``_index``
_SUBSCRIPTS = "₀₁₂₃₄₅₆₇₈₉ᵢⱼₖₘₙ"
_FROM_SUBSCRIPT = str.maketrans(_SUBSCRIPTS, "0123456789ijkmn")


def register_controller(kind: ControllerSignature, *, replace: bool = False) -> None:
    """Make ``kind`` a known controller type, under ``kind.name``.

    Registering a name twice (a built-in's included) is a programming error
    (``ValueError``) unless ``replace`` is true.
    """
    _load_builtins()
    if not is_name(kind.name):
        raise ValueError(f"controller type {kind.name!r} is not a name the grammar accepts")
    if kind.name in _CONTROLLER_TYPES and not replace:
        raise ValueError(f"controller type {kind.name!r} is already registered")
    _CONTROLLER_TYPES[kind.name] = kind


def controller_type(name: str) -> ControllerSignature | None:
    """The type called ``name`` (registered, built in, or an installed entry point), or ``None``.

    A :class:`~cbdsl.errors.CbdslError` says why an installed entry point of that
    name could not be loaded.
    """
    _load_builtins()
    hit = _CONTROLLER_TYPES.get(name)
    if hit is not None:
        return hit
    point = _entry_points().get(name)
    return None if point is None else _load_entry_point(point)


def controller_type_names() -> tuple[str, ...]:
    """Every known type name, sorted (installed entry points listed, not loaded)."""
    _load_builtins()
    return tuple(sorted({*_CONTROLLER_TYPES, *_entry_points()}))


def _load_builtins() -> None:
    global _builtins_loaded
    if not _builtins_loaded:
        _builtins_loaded = True
        importlib.import_module(BUILTIN_MODULE)


def _entry_points() -> dict[str, EntryPoint]:
    """The installed ``cbdsl.controllers`` entry points by name, listed once a process."""
    global _ENTRY_POINTS
    if _ENTRY_POINTS is None:
        _ENTRY_POINTS = {p.name: p for p in entry_points(group=ENTRY_POINT_GROUP)}
    return _ENTRY_POINTS


def _load_entry_point(point: EntryPoint) -> ControllerSignature:
    """Import an entry point's controller type and register it (once)."""
    where = f"entry point {point.name} = {point.value} ({ENTRY_POINT_GROUP})"
    try:
        kind = point.load()
    except Exception as exc:  # a third party's import failed: said, never a traceback
        raise CbdslError(
            f"controller type {point.name!r} could not be loaded: {type(exc).__name__}: {exc}",
            hint=f"from the {where}",
        ) from None
    if getattr(kind, "name", None) != point.name or not callable(getattr(kind, "build", None)):
        raise CbdslError(
            f"the {where} is not a controller type named {point.name!r}",
            hint="it must name a cbdsl.binding.ControllerType whose name is the entry point's",
        )
    _CONTROLLER_TYPES[point.name] = kind
    return kind


def register_symbol(
    name: str, ascii: str, meaning: str, *, aliases: tuple[str, ...] = (), replace: bool = False
) -> SymbolInfo:
    """Make ``name`` (spelt ``ascii`` in ASCII, or any of ``aliases``) a known σ/τ symbol."""
    info = SymbolInfo(name=name, ascii=ascii, meaning=meaning, aliases=aliases)
    if name in _SYMBOLS and not replace:
        raise ValueError(f"symbol {name!r} is already registered")
    for spelling in (name, ascii, *aliases):
        owner = _SPELLINGS.get(spelling)
        if owner is not None and owner != name:
            raise ValueError(f"spelling {spelling!r} already means symbol {owner!r}")
    _SYMBOLS[name] = info
    for spelling in (name, ascii, *aliases):
        _SPELLINGS[spelling] = name
    return info


def symbol(name: str) -> SymbolInfo | None:
    """The registered symbol whose canonical (Unicode) name is ``name``, or ``None``."""
    return _SYMBOLS.get(name)


def symbol_names() -> tuple[str, ...]:
    """The canonical symbol names in registration order (θ, Θ, x, X, θg first)."""
    return tuple(_SYMBOLS)


def resolve_symbol(text: str) -> tuple[str, str | None]:
    """``(canonical name, subscript)`` for a symbol as written.

    ``θ_i``, ``θᵢ`` and ``theta_i`` give ``("θ", "i")``; ``θg``, ``θ_g`` and ``theta_g``
    give ``("θg", None)``; ``theta_g_2`` gives ``("θg", "2")``. The longest
    known spelling before an underscore wins. Text with no known spelling (or
    an empty subscript) comes back whole, ``(text, None)``, for the checker to
    report.
    """
    known = _SPELLINGS.get(text)
    if known is not None:
        return known, None
    stem = text.rstrip(_SUBSCRIPTS)
    if stem != text and stem in _SPELLINGS:  # θᵢ, x₁: Unicode subscripts
        return _SPELLINGS[stem], text[len(stem) :].translate(_FROM_SUBSCRIPT)
    parts = text.split("_")
    for cut in range(len(parts) - 1, 0, -1):
        known = _SPELLINGS.get("_".join(parts[:cut]))
        if known is not None:
            index = "_".join(parts[cut:])
            if all(parts[cut:]):
                return known, index
            break
    return text, None


def symbol_spelling(name: str, index: str | None, *, ascii: bool = False) -> str:
    """How the formatter writes a symbol: ``θ_i``, or ``theta_i`` in ASCII."""
    info = _SYMBOLS.get(name)
    base = info.ascii if (ascii and info is not None) else name
    return base if index is None else f"{base}_{index}"


register_symbol("θ", "theta", "the manipulator's joint angles (a sensor input)")
register_symbol("Θ", "Theta", "the manipulator's joint actuators")
register_symbol("x", "x", "the base location (a sensor input)")
register_symbol("X", "X", "the base actuators (4.1.3); in 5.2 also the location in the world")
register_symbol("θg", "theta_g", "the gripper opening", aliases=("θ_g",))
