"""The names the language knows before any robot is loaded: controller types and σ/τ symbols.

A controller atom ``TYPE^<R…>φ[σ/τ]`` names its *type* (an element of the
control basis: ``H``, ``M``, ``G``) and, optionally, the symbols of its input
(σ) and output (τ) resources in the thesis's notation (θ, Θ, x, X, θg).

Both tables are plain name → info dictionaries with no heavy imports, so that
``cbdsl check`` stays light. The checker reports unknown names against them with
the valid choices. The controllers stage (``cbdsl/controllers/``) registers its
classes under the same type names; it may call :func:`register_controller_type`
with ``replace=True`` to refine a builtin's description or resource counts.

Symbols have a Unicode name (canonical, what the AST holds) and one ASCII
spelling. The parser maps either to the canonical name, so the two notations
give identical trees; an optional subscript (``θ_i``, ``x_j``, ``theta_2``) is
kept apart in :attr:`cbdsl.syntax.ast.Symbol.index`.
"""

from __future__ import annotations

import re

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = [
    "ControllerType",
    "SymbolInfo",
    "controller_type",
    "controller_type_names",
    "register_controller_type",
    "register_symbol",
    "resolve_symbol",
    "symbol",
    "symbol_names",
    "symbol_spelling",
]

#: What the grammar accepts as a name (``NAME`` in ``grammar/cbdsl.lark``).
_NAME = re.compile(r"[^\W\d]\w*")


class ControllerType(BaseModel):
    """A controller type name and how many resources one of its atoms binds."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str
    description: str
    min_resources: int = Field(default=1, ge=1)
    max_resources: int | None = Field(default=None, ge=1)

    @model_validator(mode="after")
    def _valid(self) -> ControllerType:
        if not _NAME.fullmatch(self.name):
            raise ValueError(f"controller type {self.name!r} is not a name the grammar accepts")
        if self.max_resources is not None and self.max_resources < self.min_resources:
            raise ValueError("max_resources must be at least min_resources")
        return self

    def resource_count(self) -> str:
        """``"exactly one resource"``, ``"one or more resources"``, … for messages."""
        lo, hi = self.min_resources, self.max_resources
        count = {1: "one", 2: "two", 3: "three"}
        if hi == lo:
            return f"exactly {count.get(lo, str(lo))} resource{'s' if lo > 1 else ''}"
        if hi is None:
            return f"{count.get(lo, str(lo))} or more resources"
        return f"{lo} to {hi} resources"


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
            if not _NAME.fullmatch(spelling):
                raise ValueError(f"symbol spelling {spelling!r} is not a name the grammar accepts")
        if not self.ascii.isascii():
            raise ValueError(f"the ASCII spelling of {self.name!r} must be ASCII")
        return self


_CONTROLLER_TYPES: dict[str, ControllerType] = {}
_SYMBOLS: dict[str, SymbolInfo] = {}
#: every accepted spelling (Unicode, ASCII, aliases) → canonical name
_SPELLINGS: dict[str, str] = {}
#: Unicode subscript characters a symbol may end with instead of ``_index``
_SUBSCRIPTS = "₀₁₂₃₄₅₆₇₈₉ᵢⱼₖₘₙ"
_FROM_SUBSCRIPT = str.maketrans(_SUBSCRIPTS, "0123456789ijkmn")


def register_controller_type(
    name: str,
    description: str,
    *,
    min_resources: int = 1,
    max_resources: int | None = None,
    replace: bool = False,
) -> ControllerType:
    """Make ``name`` a known controller type; returns its record.

    Registering a name twice is a programming error (``ValueError``) unless
    ``replace`` is true.
    """
    info = ControllerType(
        name=name,
        description=description,
        min_resources=min_resources,
        max_resources=max_resources,
    )
    if name in _CONTROLLER_TYPES and not replace:
        raise ValueError(f"controller type {name!r} is already registered")
    _CONTROLLER_TYPES[name] = info
    return info


def controller_type(name: str) -> ControllerType | None:
    """The registered type called ``name``, or ``None``."""
    return _CONTROLLER_TYPES.get(name)


def controller_type_names() -> tuple[str, ...]:
    """The registered type names, sorted."""
    return tuple(sorted(_CONTROLLER_TYPES))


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


register_controller_type(
    "H",
    "harmonic-function motion control: descend a Laplace potential relaxed on the "
    "resource's configuration-space grid (goals 0, obstacles 1)",
    min_resources=1,
    max_resources=1,
)
register_controller_type(
    "M",
    "kinematic conditioning: ascend the manipulability w = sqrt(det(J J^T)) of the bound resources",
    min_resources=1,
)
register_controller_type(
    "G",
    "gripper control: open or close the gripper's jaws",
    min_resources=1,
    max_resources=1,
)

register_symbol("θ", "theta", "the manipulator's joint angles (a sensor input)")
register_symbol("Θ", "Theta", "the manipulator's joint actuators")
register_symbol("x", "x", "the base location (a sensor input)")
register_symbol("X", "X", "the base actuators (4.1.3); in 5.2 also the location in the world")
register_symbol("θg", "theta_g", "the gripper opening", aliases=("θ_g",))
