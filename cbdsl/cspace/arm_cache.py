"""The arm's lookup tables on disk: a content key, and ``.npy`` files loaded memory-mapped.

Building the tables for the thesis grid takes a fraction of a second, loading
them a few milliseconds, so :meth:`cbdsl.cspace.arm.ArmLookup.build` keeps them
under ``cbdsl.paths.cache_dir() / "armlut" / KEY``. The key is a SHA-256 of
everything the tables depend on (:func:`table_key`): the robot's description
(the validated file), its URDF's bytes, the arm chain the batch kinematics
evaluates (every placement, axis, link point and radius), the joint grid, the
voxel grid and :data:`FORMAT`. A changed robot, grid or table layout therefore
gets a new key and never meets a stale table.

Writes are atomic: a table is written into a temporary folder and renamed into
place, so a reader sees a whole table or none, and two processes building the
same table at once both succeed. Each array's BLAKE2b digest is stored with its
dtype and shape in ``meta.json`` and checked on every load, so a table whose
bytes changed on disk (a flipped mask, a truncated file) is never trusted: it is
ignored and rebuilt. Arrays are read with ``allow_pickle=False``: a pickle in
the cache is refused, never executed. A cache folder that cannot be written is
not an error: the tables are then simply rebuilt next time.

Arrays derived from a table (the obstacle cells fixed in the manipulator-base
frame, for a floor and ceiling height) are kept beside it under names the
caller derives from their inputs (:func:`load_derived`, :func:`save_derived`),
each with its digest in a ``.json`` of the same name.

**Size bound.** Every robot variant (a changed link, grid or mount) gets new
tables, so the cache is bounded: after a table is stored, the least recently
used tables (by the modification time of their ``meta.json``, which a load
touches) are removed until the whole cache holds at most :func:`cache_limit`
bytes — :data:`DEFAULT_LIMIT` (4 GiB), or ``$CBDSL_CACHE_LIMIT`` (``500M``,
``2G``, ``1.5GiB`` or plain bytes). The table just stored is never removed, so a
table larger than the limit still serves the run that built it.
:func:`list_tables`, :func:`clear_tables` and :func:`prune_tables` are what
``cbdsl cache list|size|clear`` runs. A table is removed by renaming it out of
place first, so a reader sees a whole table or none.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import secrets
import shutil
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cbdsl.errors import CbdslIOError
from cbdsl.fields.grid import GridSpec
from cbdsl.paths import cache_dir
from cbdsl.robot.chain import ArmChain
from cbdsl.robot.description import resolve_model_path
from cbdsl.robot.model import RobotModel

__all__ = [
    "DEFAULT_LIMIT",
    "FORMAT",
    "LIMIT_VARIABLE",
    "StoredTable",
    "cache_limit",
    "clear_tables",
    "digest",
    "list_tables",
    "load_derived",
    "load_tables",
    "parse_size",
    "prune_tables",
    "save_derived",
    "save_tables",
    "table_folder",
    "table_key",
]

#: Version of the table layout; bump it when what a table holds changes.
FORMAT = 3

#: The cache's default size bound [bytes]: room for Tiago's 0.9 GiB tables and a few others.
DEFAULT_LIMIT = 4 << 30

#: The environment variable that sets the bound (``500M``, ``2G``, ``1.5GiB``, bytes).
LIMIT_VARIABLE = "CBDSL_CACHE_LIMIT"

#: Array name → (dtype, shape) of a stored table.
ArraySpec = Mapping[str, tuple[np.dtype, tuple[int, ...]]]


def _chain_bytes(chain: ArmChain) -> bytes:
    arrays = (
        chain.rotation,
        chain.translation,
        chain.axis,
        chain.prismatic.astype(np.uint8),
        chain.point_joint.astype(np.int64),
        chain.point_offset,
    )
    text = json.dumps([chain.joints, chain.point_names]).encode()
    return text + b"".join(np.ascontiguousarray(a, dtype=a.dtype).tobytes() for a in arrays)


def _urdf_bytes(robot: RobotModel) -> bytes:
    path = resolve_model_path(robot.description.model, robot.path)
    if path is None:
        return b""
    try:
        return path.read_bytes()
    except OSError:
        return b""


def table_key(
    robot: RobotModel,
    chain: ArmChain,
    link_pairs: np.ndarray,
    link_radii: np.ndarray,
    ee_point: int,
    grid: GridSpec,
    voxel_grid_json: str,
) -> str:
    """The cache key of one table: hex SHA-256 of everything it is computed from."""
    h = hashlib.sha256()
    parts = (
        f"cbdsl armlut format {FORMAT}".encode(),
        robot.description.model_dump_json().encode(),
        _urdf_bytes(robot),
        _chain_bytes(chain),
        np.ascontiguousarray(link_pairs, dtype=np.int64).tobytes(),
        np.ascontiguousarray(link_radii, dtype=np.float64).tobytes(),
        str(ee_point).encode(),
        grid.model_dump_json().encode(),
        voxel_grid_json.encode(),
    )
    for part in parts:
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()


def table_folder(key: str, root: Path | None = None) -> Path | None:
    """Where the table with ``key`` lives under ``root`` (default :func:`~cbdsl.paths.cache_dir`).

    ``None`` when there is no usable cache folder.
    """
    try:
        return (Path(root) if root is not None else cache_dir()) / "armlut" / key
    except (OSError, CbdslIOError):
        return None


def digest(array: np.ndarray) -> str:
    """The hex BLAKE2b digest of an array's bytes (C order), what a load checks."""
    h = hashlib.blake2b(digest_size=32)
    flat = np.ascontiguousarray(array).reshape(-1)
    step = max(1, (1 << 24) // max(1, flat.itemsize))
    for s in range(0, len(flat), step):
        h.update(np.ascontiguousarray(flat[s : s + step]).data.cast("B"))
    return h.hexdigest()


def _record(array: np.ndarray) -> dict[str, object]:
    return {"dtype": array.dtype.str, "shape": list(array.shape), "blake2b": digest(array)}


def _matches(array: np.ndarray, record: object, dtype: np.dtype, shape: tuple[int, ...]) -> bool:
    """Whether a loaded array has the dtype, shape and digest it was stored with."""
    if not isinstance(record, dict) or array.dtype != dtype or array.shape != shape:
        return False
    return record.get("shape") == list(shape) and record.get("blake2b") == digest(array)


def load_tables(
    key: str, spec: ArraySpec, root: Path | None = None
) -> dict[str, np.ndarray] | None:
    """The stored arrays of table ``key`` (read-only, memory-mapped), or ``None``.

    ``None`` when nothing is stored, or what is stored does not match the key or
    ``spec`` (each array's dtype and shape), or an array's bytes do not match the
    digest stored with it.
    """
    folder = table_folder(key, root)
    if folder is None or not (folder / "meta.json").is_file():
        return None
    try:
        meta = json.loads((folder / "meta.json").read_text(encoding="utf-8"))
        if meta.get("format") != FORMAT or meta.get("key") != key:
            return None
        records = meta.get("arrays")
        if not isinstance(records, dict):
            return None
        out = {}
        for name, (dtype, shape) in spec.items():
            array = np.load(folder / f"{name}.npy", mmap_mode="r", allow_pickle=False)
            if not _matches(array, records.get(name), dtype, shape):
                return None
            out[name] = array
        with contextlib.suppress(OSError):  # least recently used: a load counts as a use
            os.utime(folder / "meta.json")
        return out
    except (OSError, ValueError, TypeError, AttributeError, json.JSONDecodeError):
        return None


def save_tables(
    key: str,
    arrays: Mapping[str, np.ndarray],
    meta: Mapping[str, object],
    root: Path | None = None,
) -> bool:
    """Store ``arrays`` as table ``key``; ``False`` when the cache cannot be written."""
    folder = table_folder(key, root)
    if folder is None:
        return False
    tag = f"{os.getpid()}.{secrets.token_hex(4)}"
    tmp = folder.parent / f".{key}.{tag}"
    trash = folder.parent / f".{key}.{tag}.old"
    try:
        tmp.mkdir(parents=True)
        records = {}
        for name, array in arrays.items():
            data = np.ascontiguousarray(array)
            np.save(tmp / f"{name}.npy", data, allow_pickle=False)
            records[name] = _record(data)
        record = {"format": FORMAT, "key": key, **meta, "arrays": records}
        (tmp / "meta.json").write_text(json.dumps(record, indent=1), encoding="utf-8")
        if folder.exists():  # a stale or broken copy (load_tables refused it): set aside
            with contextlib.suppress(OSError):
                os.rename(folder, trash)
        os.rename(tmp, folder)
        prune_tables(cache_limit(), root, keep=(key,))
        return True
    except OSError:  # another process renamed its copy into place first
        return False
    finally:
        for leftover in (tmp, trash):
            if leftover.exists():
                shutil.rmtree(leftover, ignore_errors=True)


def load_derived(
    key: str, name: str, dtype: np.dtype, shape: tuple[int, ...], root: Path | None = None
) -> np.ndarray | None:
    """The array ``name`` stored beside table ``key``, or ``None`` (absent, mismatched or
    not matching its digest)."""
    folder = table_folder(key, root)
    if folder is None:
        return None
    try:
        record = json.loads((folder / f"{name}.json").read_text(encoding="utf-8"))
        array = np.load(folder / f"{name}.npy", allow_pickle=False)
    except (OSError, ValueError, json.JSONDecodeError):
        return None
    return array if _matches(array, record, np.dtype(dtype), shape) else None


def save_derived(key: str, name: str, array: np.ndarray, root: Path | None = None) -> bool:
    """Store ``array`` as ``name`` beside table ``key`` (which must be stored already).

    The array and then its digest are renamed into place; a reader that meets one
    writer's array with another's digest finds them different and rebuilds.
    """
    folder = table_folder(key, root)
    if folder is None or not (folder / "meta.json").is_file():
        return False
    tag = f"{os.getpid()}.{secrets.token_hex(4)}"
    tmp = folder / f".{name}.{tag}.npy"
    tmp_json = folder / f".{name}.{tag}.json"
    try:
        data = np.ascontiguousarray(array)
        np.save(tmp, data, allow_pickle=False)
        tmp_json.write_text(json.dumps(_record(data)), encoding="utf-8")
        os.replace(tmp, folder / f"{name}.npy")
        os.replace(tmp_json, folder / f"{name}.json")
        return True
    except OSError:
        for leftover in (tmp, tmp_json):
            with contextlib.suppress(OSError):
                leftover.unlink()
        return False


# -- size, listing and the bound ---------------------------------------------------------

_SIZE = re.compile(r"\s*(\d+(?:\.\d+)?)\s*([kmgt]?)(i?b)?\s*", re.IGNORECASE)
_SCALE = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def parse_size(text: str) -> int:
    """Bytes from ``"4G"``, ``"500M"``, ``"1.5GiB"``, ``"2048"`` (K, M, G, T are powers of 1024).

    Raises :class:`~cbdsl.errors.CbdslIOError` naming the accepted forms.
    """
    match = _SIZE.fullmatch(text)
    if match is None:
        raise CbdslIOError(
            f"{LIMIT_VARIABLE}={text!r} is not a size",
            hint="give bytes, or a number with K, M, G or T (powers of 1024), e.g. 2G or 500M",
        )
    return int(float(match.group(1)) * _SCALE[match.group(2).lower()])


def cache_limit() -> int:
    """The cache's size bound [bytes]: ``$CBDSL_CACHE_LIMIT``, else :data:`DEFAULT_LIMIT`."""
    text = os.environ.get(LIMIT_VARIABLE)
    return DEFAULT_LIMIT if text is None or not text.strip() else parse_size(text)


@dataclass(frozen=True)
class StoredTable:
    """One table in the cache: its key, what it is for, its size [bytes] and last use [s]."""

    key: str
    robot: str
    cells: tuple[int, ...]
    nbytes: int
    used: float
    folder: Path


def _folder_bytes(folder: Path) -> int:
    total = 0
    for entry in folder.iterdir():
        with contextlib.suppress(OSError):
            if entry.is_file() and not entry.is_symlink():
                total += entry.stat().st_size
    return total


def _armlut_root(root: Path | None) -> Path | None:
    folder = table_folder("x", root)
    return None if folder is None else folder.parent


def list_tables(root: Path | None = None) -> list[StoredTable]:
    """The tables in the cache (under ``root``, default :func:`~cbdsl.paths.cache_dir`),
    most recently used first. Folders being written or removed (``.``-names) are left out."""
    base = _armlut_root(root)
    if base is None or not base.is_dir():
        return []
    out = []
    for folder in base.iterdir():
        if folder.name.startswith(".") or folder.is_symlink() or not folder.is_dir():
            continue
        meta_path = folder / "meta.json"
        try:
            used = meta_path.stat().st_mtime
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
            robot = str(meta.get("robot", "?"))
            cells = tuple(int(c) for c in meta.get("cells", ()))
        except (OSError, ValueError, TypeError, AttributeError):
            used, robot, cells = 0.0, "?", ()  # broken: listed, and removed first
        with contextlib.suppress(OSError):
            out.append(StoredTable(folder.name, robot, cells, _folder_bytes(folder), used, folder))
    out.sort(key=lambda t: t.used, reverse=True)
    return out


def _remove(folder: Path) -> bool:
    """Rename ``folder`` out of place, then delete it; ``False`` when it cannot be."""
    trash = folder.parent / f".{folder.name}.{os.getpid()}.{secrets.token_hex(4)}.old"
    try:
        os.rename(folder, trash)
    except OSError:
        return False
    shutil.rmtree(trash, ignore_errors=True)
    return True


def _stale_leftovers(base: Path, older_than: float) -> None:
    """Temporary folders of writers that died (``.``-names older than ``older_than`` [s])."""
    now = time.time()
    for entry in base.iterdir():
        with contextlib.suppress(OSError):
            if entry.name.startswith(".") and now - entry.stat().st_mtime > older_than:
                shutil.rmtree(entry, ignore_errors=True)


def prune_tables(
    limit: int, root: Path | None = None, keep: Iterable[str] = ()
) -> list[StoredTable]:
    """Remove the least recently used tables until the cache holds at most ``limit`` bytes.

    Tables whose key is in ``keep`` stay whatever their size. Returns the removed ones.
    """
    tables = list_tables(root)
    kept = set(keep)
    total = sum(t.nbytes for t in tables)
    removed = []
    for table in reversed(tables):  # least recently used first
        if total <= limit:
            break
        if table.key in kept:
            continue
        if _remove(table.folder):
            total -= table.nbytes
            removed.append(table)
    base = _armlut_root(root)
    if base is not None and base.is_dir():
        _stale_leftovers(base, older_than=3600.0)
    return removed


def clear_tables(root: Path | None = None, keys: Iterable[str] = ()) -> list[StoredTable]:
    """Remove the tables whose key starts with one of ``keys`` (every table when none)."""
    prefixes = tuple(keys)
    removed = []
    for table in list_tables(root):
        if prefixes and not table.key.startswith(prefixes):
            continue
        if _remove(table.folder):
            removed.append(table)
    return removed
