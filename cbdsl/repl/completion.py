"""Tab completion for the REPL: commands, controller types, resources, targets, definitions.

What is offered depends on where the cursor is:

* after ``:`` at the start of the line: the command names;
* inside ``^<…>``: the robot's resource names (and aliases);
* inside an atom's or a call's ``(…)``: the world's target names and the gripper actions;
* inside a step's ``@ {…}``: the setting keys;
* elsewhere: controller types, definitions, and the statement keywords.

The vocabulary comes from the session's robot and world files each time, so
it follows ``robot``/``world`` changes. :func:`completions` is the plain logic;
:class:`SessionCompleter` adapts it to prompt_toolkit (imported only by the console).
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

from prompt_toolkit.completion import CompleteEvent, Completer, Completion
from prompt_toolkit.document import Document

from cbdsl.errors import CbdslError

if TYPE_CHECKING:
    from collections.abc import Iterator

    from cbdsl.repl.session import ReplSession

__all__ = ["SessionCompleter", "completions"]

_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*$")
_KEYWORDS = ("main", "option", "robot", "world")
_GRIPPER_ACTIONS = ("close", "open")
#: The keys of a step's own settings, ``step @ {timeout = 30 s, retries = 2}``.
_STEP_SETTINGS = ("retries", "timeout")


def _context_names(session: ReplSession) -> tuple[list[str], list[str]]:
    """The robot's resource names and the world's target names ([] where a file is wrong)."""
    from cbdsl.binding.checks import load_header

    try:
        header, _ = load_header(session.policy())
    except CbdslError:
        return [], []
    resources = []
    if header.robot is not None:
        resources = [
            alias
            for name, spec in header.robot.description.resources.items()
            for alias in (name, *spec.aliases)
        ]
    return resources, list(header.world.targets) if header.world is not None else []


def _inside(before: str, open_: str, close: str) -> bool:
    return before.rfind(open_) > before.rfind(close)


def completions(session: ReplSession, before: str) -> list[str]:
    """The words that may complete the text ``before`` the cursor, sorted."""
    from cbdsl.repl.commands import command_names
    from cbdsl.syntax.registry import controller_type_names

    stripped = before.lstrip()
    if stripped.startswith(":") and " " not in stripped:
        prefix = stripped[1:]
        return [f":{n}" for n in command_names() if n.startswith(prefix)]
    if stripped.startswith(":"):
        return []
    m = _WORD.search(before)
    prefix = m.group(0) if m else ""
    head = before[: len(before) - len(prefix)]
    resources, targets = _context_names(session)
    if _inside(head, "{", "}"):
        pool = list(_STEP_SETTINGS)
    elif _inside(head, "^<", ">"):
        pool = resources
    elif _inside(head, "(", ")"):
        pool = [*targets, *_GRIPPER_ACTIONS, "hold"]
    else:
        pool = [*controller_type_names(), *session.buffer.keys("def"), *_KEYWORDS]
    return sorted({w for w in pool if w.startswith(prefix) and w != prefix})


class SessionCompleter(Completer):
    """:func:`completions` as a prompt_toolkit completer, replacing the word at the cursor."""

    def __init__(self, session: ReplSession) -> None:
        self.session = session

    def get_completions(
        self, document: Document, complete_event: CompleteEvent
    ) -> Iterator[Completion]:
        before = document.text_before_cursor
        stripped = before.lstrip()
        if stripped.startswith(":") and " " not in stripped:
            start = -len(stripped)
        else:
            m = _WORD.search(before)
            start = -len(m.group(0)) if m else 0
        for word in completions(self.session, before):
            yield Completion(word, start_position=start)
