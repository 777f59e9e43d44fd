"""The REPL's session as a policy file being written: one entry per statement, in file order.

A session is an ordinary policy, held as text so that every diagnostic points at
a line the user can see with ``:show`` and ``:save`` writes exactly that file.
Entries are keyed by what they set (``robot``, ``world``, ``option:timeout``,
``def:move``, ``main``); entering a statement with a key already present
replaces it in place, so redefining ``move`` or the main composition is how a
composition is built up step by step. Statements are kept in the order a
policy file is read: robot, world, options, definitions (in the order they
were first entered), main.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass

__all__ = ["Buffer", "Entry", "GROUPS", "reference"]

#: Entry groups in file order; an entry's group is the part of its key before ``:``.
GROUPS: tuple[str, ...] = ("robot", "world", "option", "def", "main")


def reference(value: str) -> str:
    """A robot or world reference as a policy writes it: a bare name, or a quoted path."""
    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", value):
        return value
    return json.dumps(value, ensure_ascii=False)


@dataclass(frozen=True)
class Entry:
    """One statement of the session: its key and its text as entered (one or more lines)."""

    key: str
    text: str

    @property
    def group(self) -> str:
        return self.key.split(":", 1)[0]


@dataclass(frozen=True)
class Buffer:
    """An immutable session: its entries in file order."""

    entries: tuple[Entry, ...] = ()

    @classmethod
    def start(cls, robot: str, world: str) -> Buffer:
        """A session on ``robot`` in ``world``, with nothing else yet.

        A name is written as it is; a path (``robots/mine.toml``) as the notation's
        quoted string, so any file name reads back as the same reference.
        """
        return cls(
            (
                Entry("robot", f"robot {reference(robot)}"),
                Entry("world", f"world {reference(world)}"),
            )
        )

    def text(self) -> str:
        """The session as a policy file."""
        return "".join(f"{e.text}\n" for e in self.entries)

    def get(self, key: str) -> Entry | None:
        return next((e for e in self.entries if e.key == key), None)

    @property
    def has_main(self) -> bool:
        return self.get("main") is not None

    def keys(self, group: str) -> tuple[str, ...]:
        """The keys' names in one group, e.g. ``keys("def")`` → the defined names."""
        return tuple(e.key.split(":", 1)[1] for e in self.entries if e.group == group)

    def with_entry(self, entry: Entry) -> Buffer:
        """This session with ``entry`` replacing the one of the same key, or added to its group."""
        if self.get(entry.key) is not None:
            return Buffer(tuple(entry if e.key == entry.key else e for e in self.entries))
        rank = GROUPS.index(entry.group)
        at = sum(1 for e in self.entries if GROUPS.index(e.group) <= rank)
        return Buffer((*self.entries[:at], entry, *self.entries[at:]))

    def without(self, key: str) -> Buffer:
        return Buffer(tuple(e for e in self.entries if e.key != key))

    def lines_of(self, key: str) -> range:
        """The 1-based line numbers ``key``'s entry occupies in :meth:`text`."""
        line = 1
        for e in self.entries:
            count = e.text.count("\n") + 1
            if e.key == key:
                return range(line, line + count)
            line += count
        return range(0)
