"""``cbdsl bench --only armlut``: the arm's lookup tables and the masks drawn from them.

Figures, on the thesis robot and its full 32 × 16 × 16 × 16 × 8 grid
(1,048,576 cells), medians over repeated calls:

* a cold build of the tables (batch link kinematics of every cell centre,
  float32 link points, end-effector voxels and r_cell; no disk cache), target
  1 s, against the bare batch link kinematics of every cell in the same run;
* loading them from the disk cache (memory-mapped);
* peak memory of a cold build (tracemalloc), against the 1 GiB budget for the
  arm field plus tables, and the tables' resident size;
* the obstacle cells fixed in the manipulator-base frame (floor, ceiling, the
  base's own body), computed once per table and world height;
* obstacle cells at base poses in ``experiment2``: beside and under the
  overhanging shelf, at the drop-off table, on the open floor. The shelf figure
  has a same-run reference: the same cells by plain DDA of every link of every
  cell, without the lookup's culling or its per-link sub-grids;
* goal cells of the ``release`` point and the whole :func:`~cbdsl.cspace.arm_masks`
  call at the drop-off.
"""

from __future__ import annotations

import tempfile
import tracemalloc
from functools import partial
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from cbdsl.bench.record import BenchRecord, median_time, ms_record
from cbdsl.cspace import arm_kernels as kernels

if TYPE_CHECKING:
    from cbdsl.cspace import ArmLookup
    from cbdsl.fields.grid import GridSpec
    from cbdsl.robot.model import RobotModel
    from cbdsl.world.world import World

_ms = partial(ms_record, warmup=1)

__all__ = ["run"]

#: The obstacle poses in experiment2: (label, base pose).
POSES = (
    ("beside the shelf", (5.6, 6.0, 0.0)),
    ("under the shelf", (6.5, 6.0, 0.0)),
    ("at the drop-off table", (8.0, 7.5, 0.0)),
    ("on the open floor", (3.0, 2.0, 0.7)),
)


def run(quick: bool) -> list[BenchRecord]:
    from cbdsl.cspace import ArmLookup, arm_masks
    from cbdsl.robot import load_robot
    from cbdsl.world import load_world

    repeats = 2 if quick else 7
    robot = load_robot("pioneer2_edubot")
    grid = robot.manip.grid_spec()
    lookup = ArmLookup.build(robot, cache=False)  # compiles the kernels
    fk = _bare_fk(robot, grid, repeats)
    build = median_time(lambda: ArmLookup.build(robot, cache=False), repeats, 0)
    records = [
        BenchRecord.compare(
            "armlut: cold build, 1,048,576 cells",
            build,
            "s",
            target=1.0,
            reference="bare batch link FK of every cell",
            reference_value=fk,
        )
    ]
    with tempfile.TemporaryDirectory() as root:
        ArmLookup.build(robot, cache=root)
        load = median_time(lambda: ArmLookup.build(robot, cache=root), 5 * repeats, 1)
    records.append(BenchRecord.compare("armlut: load from the disk cache", 1e3 * load, "ms"))
    records.extend(_memory(lookup))

    world = load_world("experiment2")
    floor, ceiling = world.bounds.z

    def fixed() -> object:
        lookup._memo.clear()
        return lookup.fixed_obstacle_cells(floor, ceiling)

    records.append(
        _ms("armlut: fixed obstacle cells (floor, ceiling, base)", fixed, max(2, repeats // 2))
    )
    lookup.fixed_obstacle_cells(floor, ceiling)
    for label, pose in POSES:
        reference = None
        if label == "beside the shelf":
            plain = median_time(partial(_plain_cells, lookup, world, pose), 1, 1)
            reference = ("plain DDA of every link of every cell", plain)
        records.append(
            _ms(
                f"armlut: obstacle cells {label}",
                partial(lookup.world_obstacle_cells, world, pose),
                repeats * 2,
                reference,
            )
        )
    release = world.target("release")
    dropoff = (8.0, 7.5, 0.0)
    records.append(
        _ms(
            "armlut: goal cells of a point (release)",
            lambda: lookup.goal_cells(release, dropoff),
            repeats * 2,
        )
    )
    records.append(
        _ms(
            "armlut: arm_masks at the drop-off",
            lambda: arm_masks(lookup, world, dropoff, release),
            repeats * 2,
        )
    )
    return records


def _bare_fk(robot: RobotModel, grid: GridSpec, repeats: int) -> float:
    """Median seconds of the robot's batch link kinematics over every cell centre."""
    q = np.empty((grid.size, grid.ndim))
    kernels.cell_centres(
        0,
        np.array(grid.lower),
        np.ascontiguousarray(grid.spacing),
        np.array(grid.cells, dtype=np.int64),
        q,
    )
    return median_time(lambda: robot.link_points_batch(q), repeats, 1)


def _memory(lookup: ArmLookup) -> list[BenchRecord]:
    from cbdsl.cspace import ArmLookup
    from cbdsl.robot import load_robot

    robot = load_robot(lookup.robot_name)
    tracemalloc.start()
    try:
        ArmLookup.build(robot, cache=False)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return [
        BenchRecord.compare(
            "armlut: peak memory of a cold build", peak / 2**20, "MiB", target=1024.0
        ),
        BenchRecord.compare("armlut: tables resident", lookup.nbytes / 2**20, "MiB"),
    ]


@njit(cache=True, nogil=True)
def _plain_hits(points, pairs, which, masks, origin, size, out):  # pragma: no cover - numba
    """Every link of every cell traversed by DDA against its mask (no culling)."""
    n0, n1, n2 = masks.shape[1], masks.shape[2], masks.shape[3]
    inv = 1.0 / size
    for c in range(points.shape[1]):
        if out[c]:
            continue
        for link in range(pairs.shape[0]):
            pa, pb = pairs[link, 0], pairs[link, 1]
            ax = (np.float64(points[pa, c, 0]) - origin[0]) * inv
            ay = (np.float64(points[pa, c, 1]) - origin[1]) * inv
            az = (np.float64(points[pa, c, 2]) - origin[2]) * inv
            dx = (np.float64(points[pb, c, 0]) - origin[0]) * inv - ax
            dy = (np.float64(points[pb, c, 1]) - origin[1]) * inv - ay
            dz = (np.float64(points[pb, c, 2]) - origin[2]) * inv - az
            t0, t1 = kernels._clip_axis(ax, dx, n0, 0.0, 1.0)
            t0, t1 = kernels._clip_axis(ay, dy, n1, t0, t1)
            t0, t1 = kernels._clip_axis(az, dz, n2, t0, t1)
            if t0 > t1:
                continue
            if kernels._segment_hits(
                masks[which[link]],
                ax + t0 * dx,
                ay + t0 * dy,
                az + t0 * dz,
                ax + t1 * dx,
                ay + t1 * dy,
                az + t1 * dz,
            ):
                out[c] = True
                break


def _plain_cells(lookup: ArmLookup, world: World, pose: tuple[float, float, float]) -> np.ndarray:
    """:meth:`ArmLookup.world_obstacle_cells` by brute force (same masks, every link DDA'd)."""
    from cbdsl.cspace.arm_voxels import FixedVoxels, world_masks

    radii, group = lookup._radius_groups()
    floor, ceiling = world.bounds.z
    fixed = FixedVoxels(lookup.voxel_grid, lookup.mount, floor, ceiling, lookup.base)
    moving = world_masks(world, pose, lookup.mount, lookup.voxel_grid, radii)
    masks, which = [], np.empty(len(lookup.link_pairs), np.int64)
    for link, g in enumerate(group.tolist()):
        planes, body = fixed.masks(radii[g])
        own = planes | moving[g]
        if not lookup.base_links[link] and body is not None:
            own |= body
        masks.append(own)
        which[link] = link
    out = np.zeros(lookup.size, dtype=bool)
    _plain_hits(
        lookup.point_table,
        lookup.link_pairs,
        which,
        np.stack(masks).view(np.uint8),
        lookup.voxel_grid.lower,
        float(lookup.voxel_grid.cell_size),
        out,
    )
    return out.reshape(lookup.shape)
