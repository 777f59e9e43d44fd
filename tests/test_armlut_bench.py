"""The ``armlut`` benchmark suite runs, reports its figures, and its reference is right."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbdsl.bench import SUITES
from cbdsl.bench.armlut import POSES, _plain_cells, run
from cbdsl.cspace import ArmLookup
from cbdsl.fields.grid import GridSpec
from cbdsl.robot import load_robot
from cbdsl.world import load_world


def test_the_plain_reference_marks_the_same_cells() -> None:
    grid = GridSpec(cells=(8, 4, 4, 4, 2), lower=(0.0,) * 5, upper=(math.pi,) * 5)
    lookup = ArmLookup.build(load_robot("pioneer2_edubot"), grid, cache=False)
    world = load_world("experiment2")
    for _, pose in POSES:
        ours = lookup.world_obstacle_cells(world, pose)
        assert np.array_equal(_plain_cells(lookup, world, pose), ours)


def test_the_suite_is_registered_and_reports_its_figures(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CBDSL_CACHE_DIR", str(tmp_path))
    assert "cbdsl.bench.armlut" in SUITES
    records = {r.name: r for r in run(quick=True)}
    assert len(records) == 11
    assert all(math.isfinite(r.value) and r.value > 0 for r in records.values())
    build = records["armlut: cold build, 1,048,576 cells"]
    assert build.unit == "s" and build.target == 1.0 and build.reference_value > 0
    assert records["armlut: peak memory of a cold build"].unit == "MiB"
    shelf = records["armlut: obstacle cells beside the shelf"]
    assert shelf.ratio == shelf.value / shelf.reference_value
    assert not list(tmp_path.iterdir())  # the suite's cache was a temporary folder
