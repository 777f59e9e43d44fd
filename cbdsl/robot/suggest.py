"""Valid choices for an unknown name: the closest few, or all of them when they are few.

Robot files and command lines name joints, frames, resources and robots. When a
name is wrong the error lists what would have been valid; a URDF has dozens of
frames, so we list the closest matches first and fall back to the whole list
only when it is short.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["MAX_LISTED", "choices_for"]

#: Show every valid name when there are at most this many; otherwise the closest.
MAX_LISTED = 12


def choices_for(name: str, valid: Iterable[str], closest: int = 5) -> tuple[str, ...]:
    """The names to offer instead of ``name``: all of ``valid`` if short, else the closest.

    When no name is close and the list is long, the first :data:`MAX_LISTED` names
    (in their given order) are offered.
    """
    names = list(dict.fromkeys(valid))
    if len(names) <= MAX_LISTED:
        return tuple(names)
    near = difflib.get_close_matches(name, names, n=closest, cutoff=0.5)
    if not near:
        lowered = name.lower()
        near = [n for n in names if lowered in n.lower() or n.lower() in lowered][:closest]
    return tuple(near) if near else tuple(names[:MAX_LISTED])
