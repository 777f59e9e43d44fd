"""The ``worlds`` benchmark suite runs and reports its figures (no timing asserted)."""

from __future__ import annotations

import math

import numpy as np

from cbdsl.bench import SUITES
from cbdsl.bench.worlds import _numpy_base_map, _numpy_voxels, run
from cbdsl.cspace import VoxelGrid, map_base, obstacle_voxels, thesis_mount
from cbdsl.world import load_world


def test_the_suite_is_registered_and_reports_milliseconds() -> None:
    assert "cbdsl.bench.worlds" in SUITES
    records = run(quick=True)
    assert len(records) == 7
    assert all(r.unit == "ms" and math.isfinite(r.value) and r.value > 0 for r in records)
    referenced = [r for r in records if r.reference is not None]
    assert len(referenced) == 2 and all(r.ratio == r.value / r.reference_value for r in referenced)


def test_the_numpy_references_compute_the_same_masks() -> None:
    w = load_world("experiment2")
    assert np.array_equal(
        _numpy_base_map(w, 0.26, 0.215, (49, 49)), map_base(w, 0.26, 0.215).obstacles
    )
    grid = VoxelGrid(cells=(48, 48, 48), cell_size=0.02)
    pose = (8.0, 7.5, 0.0)
    ours = obstacle_voxels(w, pose, thesis_mount(), grid, 0.02)
    assert np.array_equal(_numpy_voxels(w, pose, thesis_mount(), grid, 0.02), ours)
