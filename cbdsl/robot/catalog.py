"""Finding robots: the shipped ``robots/*.toml`` files by name, or any file by path.

A robot is named by its file's stem (``pioneer2_edubot`` for
``robots/pioneer2_edubot.toml``). Anything that looks like a path (it ends in
``.toml`` or holds a path separator) is taken as one, so users can keep robots of
their own anywhere. Built models are cached per file and modification time:
building Tiago's reduced model takes tens of milliseconds, and every stage asks.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from cbdsl.errors import CbdslIOError, UsageError
from cbdsl.paths import data_dir
from cbdsl.robot.suggest import choices_for

if TYPE_CHECKING:  # the model needs Pinocchio; finding files must not
    from cbdsl.robot.model import RobotModel

__all__ = ["load_robot", "robot_names", "robot_path"]


def robot_names() -> tuple[str, ...]:
    """The shipped robots' names, sorted."""
    return tuple(sorted(p.stem for p in data_dir("robots").glob("*.toml")))


def _looks_like_path(name: str) -> bool:
    return name.endswith(".toml") or os.sep in name or "/" in name


def robot_path(name: str) -> Path:
    """The description file for a shipped robot's name, or ``name`` itself when it is a path.

    Raises :class:`~cbdsl.errors.UsageError` (with the shipped names as choices) for an
    unknown name and :class:`~cbdsl.errors.CbdslIOError` for a missing file.
    """
    if "\x00" in name:
        raise CbdslIOError(f"no such robot file: {name!r}")
    if _looks_like_path(name):
        path = Path(name)
        if not _quietly(path.exists):
            raise CbdslIOError(f"no such robot file: {name}")
        return path
    path = data_dir("robots") / f"{name}.toml"
    if not _quietly(path.is_file):
        names = robot_names()
        raise UsageError(f"unknown robot {name!r}", choices=choices_for(name, names))
    return path


def _quietly(test) -> bool:
    """A path test, false for a name the system cannot even look up (too long)."""
    try:
        return bool(test())
    except (OSError, ValueError):
        return False


@lru_cache(maxsize=16)
def _load(path: str, mtime_ns: int) -> RobotModel:
    from cbdsl.robot.builder import build_robot  # lazily: Pinocchio, only when a robot is built

    return build_robot(path)


def load_robot(name: str) -> RobotModel:
    """The :class:`RobotModel` of a shipped robot (by name) or of a robot file (by path).

    The model is cached: callers share one instance (and its Pinocchio ``Data``).
    """
    path = robot_path(name).resolve()
    return _load(str(path), path.stat().st_mtime_ns)
