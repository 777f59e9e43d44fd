"""Loading a policy for a run: read, parse, re-target and bind it.

:func:`load_policy` takes a policy file or its text, optionally puts it on
another robot or in another world (its header is rewritten in place, so
diagnostics still point at the file as written) and binds it. The result, a
:class:`LoadedPolicy`, keeps the source, so that :meth:`LoadedPolicy.with_main`
can bind the same policy with another ``main`` (``cbdsl run --compare``).
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from cbdsl.errors import CbdslError, UsageError

if TYPE_CHECKING:
    from cbdsl.binding.bound import BoundPolicy
    from cbdsl.composition.tree import Mode
    from cbdsl.syntax.ast import Policy

__all__ = [
    "LoadedPolicy",
    "check_header_options",
    "load_policy",
    "replace_header",
    "replace_main",
    "replace_statement",
]


@dataclass(frozen=True)
class LoadedPolicy:
    """A bound policy with the text it was bound from and how long loading took.

    ``load_s`` is the wall time [s] of reading, parsing, checking and binding.
    """

    bound: BoundPolicy
    policy: Policy
    text: str
    file: str | None
    mode: Mode | None
    load_s: float

    @property
    def name(self) -> str:
        """The policy's file name (``<text>`` for a policy given as text)."""
        return Path(self.file).name if self.file else "<text>"

    def with_main(self, expr: str) -> LoadedPolicy:
        """The same policy (robot, world, definitions, options) bound with ``main = expr``."""
        return _bind_text(replace_main(self.text, self.policy, expr), self.file, self.mode)


def replace_statement(text: str, statement, new: str) -> str:
    """``text`` with the source of one parsed ``statement`` replaced by ``new``."""
    from cbdsl.source import offsets

    start, end = offsets(text, statement.span)
    return f"{text[:start]}{new}{text[end:]}"


def replace_main(text: str, policy: Policy, expr: str) -> str:
    """The policy's text with its ``main = …`` statement replaced by ``main = expr``."""
    from cbdsl.syntax.ast import MainDecl

    main = next((s for s in policy.statements if isinstance(s, MainDecl)), None)
    if main is None:
        return f"{text.rstrip()}\nmain = {expr}\n"
    return replace_statement(text, main, f"main = {expr}")


def replace_header(
    text: str, policy: Policy, *, robot: str | None = None, world: str | None = None
) -> str:
    """The policy's text with its ``robot`` and/or ``world`` declaration replaced.

    Later statements keep their lines (a header statement is one line), so
    diagnostics still point at the file as written.
    """
    from cbdsl.syntax.ast import RobotDecl, WorldDecl

    for kind, value, word in ((WorldDecl, world, "world"), (RobotDecl, robot, "robot")):
        if value is None:
            continue
        decl = next((s for s in policy.statements if isinstance(s, kind)), None)
        new = f"{word} {_name_or_path(value)}"
        text = replace_statement(text, decl, new) if decl is not None else f"{new}\n{text}"
    return text


def check_header_options(robot: str | None, world: str | None, *, prefix: str = "--") -> None:
    """``robot`` and ``world`` name things that exist, or a usage error lists what does."""
    from cbdsl.robot.catalog import robot_path
    from cbdsl.world.load import resolve_world

    for flag, value, resolve in (("robot", robot, robot_path), ("world", world, resolve_world)):
        if value is None:
            continue
        try:
            resolve(value)
        except CbdslError as exc:
            d = exc.diagnostics[0]
            raise UsageError(
                f"{prefix}{flag}: {d.message}", choices=d.choices, hint=d.hint
            ) from None


def _name_or_path(value: str) -> str:
    """A bare name as it is; a path as a quoted string (the notation's file reference)."""
    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", value):
        return value
    return json.dumps(value, ensure_ascii=False)


def _source(path_or_text: str | Path) -> tuple[str, str | None]:
    """The policy's text and file name: a ``Path``, or a one-line string naming a file, is read."""
    if isinstance(path_or_text, str) and ("\n" in path_or_text or "=" in path_or_text):
        return path_or_text, None
    from cbdsl.source import read_source

    return read_source(path_or_text), str(path_or_text)


def _bind_text(
    text: str, file: str | None, mode: Mode | None, cache: dict | None = None
) -> LoadedPolicy:
    from cbdsl.binding.binder import bind
    from cbdsl.syntax import parse_policy

    began = time.perf_counter()
    policy = parse_policy(text, file=file)
    bound = bind(policy, mode=mode, cache=cache)
    return LoadedPolicy(bound, policy, text, file, mode, time.perf_counter() - began)


def load_policy(
    path_or_text: str | Path,
    *,
    robot: str | None = None,
    world: str | None = None,
    mode: str | Mode | None = None,
    cache: dict | None = None,
    file: str | None = None,
) -> LoadedPolicy:
    """Read (or take), parse, check and bind a policy; every problem is a ``CbdslError``.

    ``path_or_text`` is a policy file (a ``Path``, or a string naming one) or
    the policy's text (a string holding a line break or ``=``). ``robot`` and
    ``world`` (a shipped name or a file path) replace the header's; ``mode``
    (``projection``, ``search`` or ``nullspace``) overrides ``option subject_to``.
    ``cache`` is passed to the binder: the same dict for the same robot and world
    reuses their maps and lookup tables (``cbdsl sweep`` keeps one per worker).
    ``file`` names a policy given as text in diagnostics (a file given is named itself).
    """
    from cbdsl.composition.tree import Mode
    from cbdsl.syntax import parse_policy

    began = time.perf_counter()
    modes = tuple(m.value for m in Mode)
    if mode is not None and str(mode) not in modes:
        raise UsageError(f"unknown subject-to mode {mode!r}", choices=modes)
    text, named = _source(path_or_text)
    file = named if named is not None else file
    if robot is not None or world is not None:
        check_header_options(robot, world, prefix="")
        text = replace_header(text, parse_policy(text, file=file), robot=robot, world=world)
    loaded = _bind_text(text, file, Mode(str(mode)) if mode is not None else None, cache)
    return LoadedPolicy(
        loaded.bound,
        loaded.policy,
        text,
        file,
        loaded.mode,
        time.perf_counter() - began,
    )
