"""What counts as a failure of one case."""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["FAILURES", "Outcome", "judge"]

#: The failure classes, in the order reports list them.
FAILURES = ("traceback", "internal", "signal", "hang", "unlocated")

_LOCATED = re.compile(r"^\S.*?:\d+:\d+: (error|warning): ")
_DIAGNOSTIC = re.compile(r"^(?:(\S.*?): )?error: ")


@dataclass(frozen=True)
class Outcome:
    """What a case did: its exit status (negative: killed by that signal), its output."""

    rc: int | None  # None: it hung and was killed
    stdout: str = ""
    stderr: str = ""
    traceback: str = ""
    seconds: float = 0.0


def judge(outcome: Outcome, *, about_content: bool, empty_file: bool = False) -> str | None:
    """The failure class of an outcome, or ``None`` when the case behaved.

    ``about_content``: the case feeds a file's content, so an error (exit 1) must
    point at a line (``file:line:col: error:``); an empty file is the one case
    with nothing to point at.
    """
    if outcome.rc is None:
        return "hang"
    if outcome.traceback or "Traceback (most recent call last)" in outcome.stderr:
        return "traceback"
    if outcome.rc < 0:
        return "signal"
    if outcome.rc == 70 or "internal error" in outcome.stderr:
        return "internal"
    if about_content and outcome.rc == 1 and not empty_file:
        for line in outcome.stderr.splitlines():
            if _DIAGNOSTIC.match(line) and not _LOCATED.match(line):
                return "unlocated"
    return None
