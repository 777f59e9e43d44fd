"""Finding and loading world files: by name from the shipped worlds, or by path.

A policy header names its world (``world experiment1``); the name resolves to
``policies/worlds/experiment1.toml`` in the shipped data (see
:func:`cbdsl.paths.data_dir`). Anything that looks like a path (it ends in
``.toml`` or holds a ``/``) or names an existing file is read as a path.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from cbdsl.datafile import model_from_text, read_keyed
from cbdsl.errors import CbdslIOError, WorldFileError
from cbdsl.paths import data_dir
from cbdsl.source import Span
from cbdsl.world.world import NAME_PATTERN, World

__all__ = ["load_world", "resolve_world", "shipped_worlds", "worlds_dir"]


def worlds_dir() -> Path:
    """The folder of shipped world files, ``policies/worlds/``."""
    return data_dir("policies") / "worlds"


def shipped_worlds() -> tuple[str, ...]:
    """Names of the shipped worlds, sorted."""
    folder = worlds_dir()
    return tuple(sorted(p.stem for p in folder.glob("*.toml"))) if folder.is_dir() else ()


def resolve_world(ref: str | Path, span: Span | None = None) -> Path:
    """The file a world reference means: a path as given, or a shipped world's name.

    Raises :class:`~cbdsl.errors.CbdslIOError` for a path that does not exist and
    :class:`~cbdsl.errors.WorldFileError` (listing the shipped worlds) for an
    unknown name.
    """
    text = str(ref)
    if "\x00" in text:
        raise CbdslIOError(f"no such world file: {text!r}", span=span)
    path = Path(ref)
    looks_like_path = isinstance(ref, Path) or text.endswith(".toml") or "/" in text or "\\" in text
    if looks_like_path or _is_file(path):
        if not _exists(path):
            raise CbdslIOError(f"no such world file: {text}", span=span)
        return path
    if not NAME_PATTERN.fullmatch(text):
        raise WorldFileError(
            f"{text!r} is neither a world file nor a world name",
            span=span,
            choices=shipped_worlds(),
        )
    candidate = worlds_dir() / f"{text}.toml"
    if not _is_file(candidate):
        raise WorldFileError(
            f"no world named {text!r}",
            span=span,
            choices=shipped_worlds(),
            hint="give a path to a .toml file for a world of your own",
        )
    return candidate


def _exists(path: Path) -> bool:
    """``path.exists()``, false for a name the system cannot even look up (too long)."""
    try:
        return path.exists()
    except (OSError, ValueError):
        return False


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def load_world(ref: str | Path, span: Span | None = None) -> World:
    """Load and validate a world by name or path.

    Every problem in the file is reported at once, each at its key's line, as a
    :class:`~cbdsl.errors.WorldFileError`. ``span`` (where the reference was
    written, e.g. a policy header) is attached to the error for an unknown name.
    A file already loaded with the same bytes is not validated again (the REPL asks
    on every input): the cache is keyed on the path (as given and resolved) and a hash
    of the bytes.
    """
    return _load_world(*read_keyed(resolve_world(ref, span), "world file"))


@lru_cache(maxsize=32)
def _load_world(file: str, where: str, digest: str, text: str) -> World:
    path = Path(file)
    world = model_from_text(text, file, World, WorldFileError, {"path": path})
    return world.with_source(path)
