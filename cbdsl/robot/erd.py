"""Where example-robot-data's robot descriptions are installed.

The ``example-robot-data`` wheel (cmeel) ships URDFs and meshes as data only, under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots``; it has no Python
module to ask. We look for that folder on ``sys.path`` and in the site-packages
folders, never on the network. ``$CBDSL_ERD_DIR`` overrides the search (a checkout
of the data elsewhere).
"""

from __future__ import annotations

import contextlib
import os
import site
import sys
from functools import cache
from pathlib import Path

__all__ = ["ERD_RELATIVE", "erd_dir", "erd_search_paths"]

#: The data folder relative to a site-packages folder.
ERD_RELATIVE = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


def erd_search_paths() -> list[Path]:
    """The folders searched, in order: ``$CBDSL_ERD_DIR``, then each site-packages candidate."""
    out: list[Path] = []
    override = os.environ.get("CBDSL_ERD_DIR")
    if override:
        out.append(Path(override))
    roots: list[str] = list(sys.path)
    with contextlib.suppress(AttributeError):  # some virtualenv builds lack it
        roots.extend(site.getsitepackages())
    user = site.getusersitepackages() if hasattr(site, "getusersitepackages") else None
    if isinstance(user, str):
        roots.append(user)
    for root in dict.fromkeys(roots):
        if root:
            out.append(Path(root) / ERD_RELATIVE)
    return out


@cache
def erd_dir() -> Path | None:
    """The installed ``example-robot-data/robots`` folder, or ``None`` when it is not installed."""
    for candidate in erd_search_paths():
        if candidate.is_dir():
            return candidate.resolve()
    return None
