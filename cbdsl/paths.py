"""Where the shipped data lives: the grammar, robot files and policies.

In a source checkout (or an editable install) they are the top-level folders
``grammar/``, ``robots/`` and ``policies/``. A wheel carries the same folders as
package data under ``cbdsl/_data/`` (see ``pyproject.toml``). This module is the
only place that knows both layouts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from cbdsl.errors import CbdslIOError

__all__ = ["DataKind", "cache_dir", "data_dir"]

DataKind = Literal["grammar", "robots", "policies"]

_PACKAGE = Path(__file__).resolve().parent


def data_dir(kind: DataKind) -> Path:
    """The folder holding the shipped ``kind`` files, installed or in a checkout."""
    for candidate in (_PACKAGE / "_data" / kind, _PACKAGE.parent / kind):
        if candidate.is_dir():
            return candidate
    raise CbdslIOError(
        f"cannot find the shipped {kind!r} folder next to the cbdsl package at {_PACKAGE}",
        hint="reinstall cbdsl; the wheel must carry cbdsl/_data/",
    )


def cache_dir() -> Path:
    """A writable folder for derived data (arm lookup tables, numba caches).

    ``$CBDSL_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/cbdsl`` or ``~/.cache/cbdsl``.
    """
    import os

    root = os.environ.get("CBDSL_CACHE_DIR")
    if root:
        path = Path(root)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        path = (Path(xdg) if xdg else Path.home() / ".cache") / "cbdsl"
    path.mkdir(parents=True, exist_ok=True)
    return path
