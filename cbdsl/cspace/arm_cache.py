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
same table at once both succeed. A folder that cannot be read back (truncated,
wrong shapes) is ignored and rebuilt. A cache folder that cannot be written is
not an error: the tables are then simply rebuilt next time.

Arrays derived from a table (the obstacle cells fixed in the manipulator-base
frame, for a floor and ceiling height) are kept beside it under names the
caller derives from their inputs (:func:`load_derived`, :func:`save_derived`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import shutil
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from cbdsl.errors import CbdslIOError
from cbdsl.fields.grid import GridSpec
from cbdsl.paths import cache_dir
from cbdsl.robot.chain import ArmChain
from cbdsl.robot.description import resolve_model_path
from cbdsl.robot.model import RobotModel

__all__ = [
    "FORMAT",
    "load_derived",
    "load_tables",
    "save_derived",
    "save_tables",
    "table_folder",
    "table_key",
]

#: Version of the table layout; bump it when what a table holds changes.
FORMAT = 1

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


def load_tables(
    key: str, spec: ArraySpec, root: Path | None = None
) -> dict[str, np.ndarray] | None:
    """The stored arrays of table ``key`` (read-only, memory-mapped), or ``None``.

    ``None`` when nothing is stored, or what is stored does not match the key or
    ``spec`` (each array's dtype and shape).
    """
    folder = table_folder(key, root)
    if folder is None or not (folder / "meta.json").is_file():
        return None
    try:
        meta = json.loads((folder / "meta.json").read_text(encoding="utf-8"))
        if meta.get("format") != FORMAT or meta.get("key") != key:
            return None
        out = {}
        for name, (dtype, shape) in spec.items():
            array = np.load(folder / f"{name}.npy", mmap_mode="r", allow_pickle=False)
            if array.dtype != dtype or array.shape != shape:
                return None
            out[name] = array
        return out
    except (OSError, ValueError, TypeError, json.JSONDecodeError):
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
    tmp = folder.parent / f".{key}.{os.getpid()}.{secrets.token_hex(4)}"
    try:
        tmp.mkdir(parents=True)
        for name, array in arrays.items():
            np.save(tmp / f"{name}.npy", np.ascontiguousarray(array), allow_pickle=False)
        record = {"format": FORMAT, "key": key, **meta}
        (tmp / "meta.json").write_text(json.dumps(record, indent=1), encoding="utf-8")
        if folder.exists():  # a stale or broken copy (load_tables refused it)
            shutil.rmtree(folder, ignore_errors=True)
        os.rename(tmp, folder)
        return True
    except OSError:
        return False
    finally:
        if tmp.exists():
            with contextlib.suppress(OSError):
                shutil.rmtree(tmp)


def load_derived(
    key: str, name: str, dtype: np.dtype, shape: tuple[int, ...], root: Path | None = None
) -> np.ndarray | None:
    """The array ``name`` stored beside table ``key``, or ``None`` (absent or mismatched)."""
    folder = table_folder(key, root)
    if folder is None:
        return None
    try:
        array = np.load(folder / f"{name}.npy", allow_pickle=False)
    except (OSError, ValueError):
        return None
    return array if array.dtype == dtype and array.shape == shape else None


def save_derived(key: str, name: str, array: np.ndarray, root: Path | None = None) -> bool:
    """Store ``array`` as ``name`` beside table ``key`` (which must be stored already)."""
    folder = table_folder(key, root)
    if folder is None or not (folder / "meta.json").is_file():
        return False
    tmp = folder / f".{name}.{os.getpid()}.{secrets.token_hex(4)}.npy"
    try:
        np.save(tmp, np.ascontiguousarray(array), allow_pickle=False)
        os.replace(tmp, folder / f"{name}.npy")
        return True
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()
        return False
