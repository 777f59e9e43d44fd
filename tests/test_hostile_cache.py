"""The arm tables' disk cache is untrusted: digests catch changed bytes, pickles are refused,
and writers racing on one key leave a whole table."""

from __future__ import annotations

import math
import multiprocessing
import pickle
from pathlib import Path

import numpy as np
import pytest

from cbdsl.cspace import ArmLookup
from cbdsl.cspace.arm_cache import (
    digest,
    load_derived,
    load_tables,
    save_derived,
    save_tables,
    table_folder,
)
from cbdsl.fields.grid import GridSpec
from cbdsl.robot import load_robot

COARSE = GridSpec(cells=(8, 4, 4, 4, 2), lower=(0.0,) * 5, upper=(math.pi,) * 5)


@pytest.fixture(autouse=True)
def _private_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CBDSL_CACHE_DIR", str(tmp_path / "cache"))


def _rewrite_in_place(path: Path, change) -> None:
    """Change an array's values on disk, keeping its .npy header (dtype and shape) intact."""
    array = np.load(path, mmap_mode="r+", allow_pickle=False)
    array[...] = change(np.array(array))
    array.flush()
    del array


def test_a_table_with_changed_values_is_rebuilt_not_trusted() -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE)
    folder = table_folder(first.key)
    assert folder is not None
    _rewrite_in_place(folder / "point_table.npy", lambda a: -a)
    again = ArmLookup.build(robot, COARSE)
    assert not again.loaded
    np.testing.assert_array_equal(again.point_table, first.point_table)
    assert ArmLookup.build(robot, COARSE).loaded  # stored whole again


def test_an_inverted_derived_mask_is_recomputed() -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE)
    fixed = first.fixed_obstacle_cells(0.0, 2.0).copy()
    assert fixed.any() and not fixed.all()
    folder = table_folder(first.key)
    assert folder is not None
    (mask,) = folder.glob("fixed-*.npy")
    _rewrite_in_place(mask, np.logical_not)
    name = mask.stem
    assert load_derived(first.key, name, np.dtype(bool), fixed.shape) is None
    again = ArmLookup.build(robot, COARSE)
    assert again.loaded  # the table itself is intact
    np.testing.assert_array_equal(again.fixed_obstacle_cells(0.0, 2.0), fixed)


def test_a_truncated_derived_mask_is_recomputed() -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE)
    fixed = first.fixed_obstacle_cells(0.0, 2.0).copy()
    folder = table_folder(first.key)
    assert folder is not None
    (mask,) = folder.glob("fixed-*.npy")
    mask.write_bytes(mask.read_bytes()[:100])
    assert load_derived(first.key, mask.stem, np.dtype(bool), fixed.shape) is None
    again = ArmLookup.build(robot, COARSE)
    np.testing.assert_array_equal(again.fixed_obstacle_cells(0.0, 2.0), fixed)


class _Marker:
    """Unpickling this creates a file: the test's proof that a pickle ran."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


def test_a_pickle_in_the_cache_is_refused_never_run(tmp_path: Path) -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE)
    folder = table_folder(first.key)
    assert folder is not None
    marker = tmp_path / "pickle-ran"
    payload = np.empty(COARSE.size, dtype=object)
    payload[0] = _Marker(str(marker))
    np.save(folder / "ee_voxel.npy", payload, allow_pickle=True)
    pickle.dumps(payload[0])  # the payload is a real pickle
    again = ArmLookup.build(robot, COARSE)
    assert not again.loaded and not marker.exists()
    np.testing.assert_array_equal(again.ee_voxel, first.ee_voxel)


def test_a_table_without_digests_is_not_trusted(tmp_path: Path) -> None:
    arrays = {"a": np.arange(10, dtype=np.int32)}
    spec = {"a": (np.dtype(np.int32), (10,))}
    assert save_tables("k" * 64, arrays, {}, root=tmp_path)
    assert load_tables("k" * 64, spec, root=tmp_path) is not None
    meta = tmp_path / "armlut" / ("k" * 64) / "meta.json"
    meta.write_text(meta.read_text().replace('"blake2b"', '"nothing"'))
    assert load_tables("k" * 64, spec, root=tmp_path) is None


def test_the_digest_sees_every_byte() -> None:
    rng = np.random.default_rng(7)
    a = rng.random((3, 50, 3)).astype(np.float32)
    b = a.copy()
    b[2, 49, 2] = np.nextafter(b[2, 49, 2], np.float32(2))
    assert digest(a) == digest(a.copy()) and digest(a) != digest(b)


def _writer(root: str, key: str, rounds: int, barrier) -> None:
    arrays = {
        "table": np.arange(200_000, dtype=np.float32).reshape(2, 100_000),
        "index": np.arange(100_000, dtype=np.int32),
    }
    barrier.wait()
    for _ in range(rounds):
        save_tables(key, arrays, {"robot": "r"}, root=Path(root))
        save_derived(key, "fixed-x", arrays["index"] % 2 == 0, root=Path(root))


def test_two_processes_writing_one_key_leave_a_whole_table(tmp_path: Path) -> None:
    ctx = multiprocessing.get_context("fork")
    barrier = ctx.Barrier(2)
    key = "c" * 64
    procs = [ctx.Process(target=_writer, args=(str(tmp_path), key, 15, barrier)) for _ in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    spec = {
        "table": (np.dtype(np.float32), (2, 100_000)),
        "index": (np.dtype(np.int32), (100_000,)),
    }
    tables = load_tables(key, spec, root=tmp_path)
    assert tables is not None
    np.testing.assert_array_equal(tables["index"], np.arange(100_000))
    mask = load_derived(key, "fixed-x", np.dtype(bool), (100_000,), root=tmp_path)
    assert mask is not None and mask.sum() == 50_000
    leftovers = [p.name for p in (tmp_path / "armlut").iterdir() if p.name.startswith(".")]
    assert leftovers == []
