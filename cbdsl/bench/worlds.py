"""``cbdsl bench --only worlds``: the cost of mapping a world into the robot's grids.

Figures (medians over repeated calls, on the shipped ``experiment2`` world with
the thesis robot: footprint radius 0.26 m, base height 0.215 m, Appendix A mount):

* base mapping on the thesis's 49 × 49 grid, and on 1000 × 1000 (the scaling
  case the design asks to stay in milliseconds);
* obstacle voxelisation on the 96³ cube at three base poses: at the drop-off
  (table, floor and walls in reach), in the doorway (two walls) and in the open
  (only the floor): it runs whenever the base moves;
* goal voxels of experiment 1's line at the start pose.

No targets are set for this suite. Two records carry a same-run reference: the
same mask computed by plain vectorised NumPy over every cell or voxel centre
(:mod:`cbdsl.geometry.polygon` distances, no culling, no kernels), which is what the
windowed numba kernels replace.
"""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from cbdsl.bench.record import BenchRecord, median_time, ms_record

if TYPE_CHECKING:
    from cbdsl.cspace import VoxelGrid
    from cbdsl.world.world import World

_ms = partial(ms_record, warmup=2)

__all__ = ["run"]


def run(quick: bool) -> list[BenchRecord]:
    from cbdsl.cspace import VoxelGrid, goal_voxels, map_base, obstacle_voxels, thesis_mount
    from cbdsl.world import load_world

    repeats = 5 if quick else 50
    w2 = load_world("experiment2")
    w1 = load_world("experiment1")
    mount = thesis_mount()
    grid = VoxelGrid()
    base_ref = median_time(lambda: _numpy_base_map(w2, 0.26, 0.215, (49, 49)), repeats, 1)
    records = [
        _ms(
            "worlds: base map 49×49 (experiment2)",
            lambda: map_base(w2, 0.26, 0.215),
            repeats,
            reference=("numpy, every cell", base_ref),
        ),
        _ms(
            "worlds: base map 49×49 conservative",
            lambda: map_base(w2, 0.26, 0.215, conservative=True),
            repeats,
        ),
        _ms(
            "worlds: base map 1000×1000",
            lambda: map_base(w2, 0.26, 0.215, cells=(1000, 1000)),
            max(3, repeats // 5),
        ),
    ]
    dropoff = (8.0, 7.5, 0.0)
    voxel_ref = median_time(
        lambda: _numpy_voxels(w2, dropoff, mount, grid, 0.02), max(2, repeats // 10), 1
    )
    for label, pose in (
        ("drop-off", dropoff),
        ("doorway", (5.0, 4.6, 0.0)),
        ("open floor", (3.0, 2.0, 0.7)),
    ):
        records.append(
            _ms(
                f"worlds: obstacle voxels 96³ at {label}",
                partial(obstacle_voxels, w2, pose, mount, grid, 0.02),
                repeats,
                reference=("numpy, every voxel", voxel_ref) if pose == dropoff else None,
            )
        )
    line = w1.cartesian_target("line")
    records.append(
        _ms(
            "worlds: goal voxels 96³ (experiment1 line at A)",
            lambda: goal_voxels(line, (2.0, 3.0, 0.0), mount, grid),
            repeats,
        )
    )
    return records


def _numpy_base_map(
    world: World, radius: float, base_height: float, cells: tuple[int, int]
) -> np.ndarray:
    """The centre-mode base map by brute force: every cell against every obstacle."""
    from cbdsl.cspace import base_grid
    from cbdsl.geometry.polygon import distance

    grid = base_grid(world, cells)
    axes = [grid.lower[d] + (np.arange(grid.cells[d]) + 0.5) * grid.spacing[d] for d in (0, 1)]
    c = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    b = world.bounds
    d = np.minimum.reduce(
        [c[..., 0] - b.x[0], b.x[1] - c[..., 0], c[..., 1] - b.y[0], b.y[1] - c[..., 1]]
    )
    for ob in world.base_obstacles(base_height).values():
        d = np.minimum(d, distance(ob.footprint, c))
    return d <= radius


def _numpy_voxels(
    world: World,
    pose: tuple[float, float, float],
    mount: np.ndarray,
    grid: VoxelGrid,
    inflate: float,
) -> np.ndarray:
    """The obstacle voxels by brute force: every voxel centre against every prism and wall."""
    from cbdsl.cspace import manip_in_world, transform_points

    idx = np.stack(np.meshgrid(*(np.arange(n) for n in grid.cells), indexing="ij"), axis=-1)
    p = transform_points(manip_in_world(pose, mount), grid.centre(idx))
    lo, hi = world.bounds.lower, world.bounds.upper
    d = np.minimum((p - lo).min(axis=-1), (hi - p).min(axis=-1))
    for ob in world.obstacles.values():
        d = np.minimum(d, ob.distance(p))
    return d <= inflate + grid.half_diagonal
