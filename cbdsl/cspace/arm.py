"""The joint side of the arm's C-space mapping: lookup tables from joint cells to space.

The thesis marks the arm's obstacles and goals in its 5-D joint grid through
lookup tables between joint cells and 10 mm Cartesian cells of a 960 mm cube in
the manipulator-base frame (section 5.1.1.1, Table 5.1); it computed them on a
cluster. :class:`ArmLookup` holds, for **every** joint cell centre of the arm's
grid (32 × 16 × 16 × 16 × 8 = 1,048,576 cells for the thesis arm):

* ``points``: every link end point [m, manip-base frame], float32, from the
  robot's batch link kinematics (:meth:`~cbdsl.robot.model.RobotModel.link_points_batch`);
* ``ee_voxel``: the end effector's voxel (flat index into the
  :class:`~cbdsl.cspace.voxels.VoxelGrid`, −1 outside it); the thesis's table
  (voxel → list of joint cells) is :meth:`ArmLookup.ee_cells`, a CSR index built
  on first use;
* ``cell_reach``: ``r_cell`` [m], how far the end effector can move within the
  cell (see *Goals*).

:meth:`ArmLookup.build` computes them in a few tenths of a second and keeps them
on disk (:mod:`cbdsl.cspace.arm_cache`); a second build loads them memory-mapped.

**Obstacles.** A joint cell is an obstacle when one of its links, at the cell
centre, passes through an occupied voxel. Voxel masks are inflated by the link's
radius plus half a voxel diagonal (:func:`~cbdsl.cspace.voxels.obstacle_voxels`:
a voxel is occupied when its centre lies within that distance of the obstacle),
and each link segment is traversed exactly, voxel by voxel (3-D DDA, see
:mod:`cbdsl.cspace.arm_kernels`). That is enough for no capsule to slip
through: if the capsule of radius r touches the obstacle, some point x of the
segment lies within r of it; x lies in (the closure of) a traversed voxel, whose
centre is within half a diagonal of x, hence within r + half a diagonal of the
obstacle, so that voxel is occupied. (Sampling the segment every half voxel
would not be: a sample can land up to a quarter voxel from x.)
:meth:`ArmLookup.world_obstacle_cells` (what :func:`arm_masks` calls) splits
the obstacles into those fixed in the manipulator-base frame (floor, ceiling,
the base's own body: :mod:`cbdsl.cspace.arm_voxels`), mapped once and memoised,
and the world's obstacles and side walls, voxelised and mapped at each base
pose for the cells not already blocked; poses with nothing in reach cost a few
voxelisations and no cell tests.

**Goals.** A joint cell is a goal when its centre's end effector lies within
``tolerance + r_cell`` of the target, so a goal is never lost between cell
centres. ``r_cell`` is exact, not a first-order estimate: moving the joints one
after the other from the centre to any configuration in the cell, joint k turns
the end effector about its axis on a circle of radius ρ_k, the end effector's
distance from that axis, which depends only on the joints after k (still at
their centre values). The move is at most ρ_k·h_k/2 for each joint, so
``r_cell = Σ_k ρ_k(centre)·h_k/2`` (h_k/2 for a prismatic joint). ρ_k is the
norm of the Jacobian's k-th translational column; the table reads it off the
chord to the neighbouring cell centre, ``|EE(c + e_k) − EE(c)| = 2 ρ_k sin(h_k/2)``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cbdsl.cspace import arm_kernels as kernels
from cbdsl.cspace.arm_cache import load_derived, load_tables, save_derived, save_tables, table_key
from cbdsl.cspace.arm_voxels import POINT_SLACK, FixedVoxels, world_masks
from cbdsl.cspace.frames import manip_in_world
from cbdsl.cspace.voxels import AUTO_CELL_SIZE, AUTO_VOXEL_BUDGET, VoxelGrid, fit_voxel_grid
from cbdsl.errors import BindingError, ParameterError
from cbdsl.fields.grid import GridSpec
from cbdsl.robot.chain import ArmChain
from cbdsl.robot.description import BaseSpec
from cbdsl.robot.limits import MAX_VOXEL_CELLS
from cbdsl.robot.model import RobotModel
from cbdsl.world.targets import (
    BoxTarget,
    CartesianTarget,
    LineTarget,
    PointTarget,
    PostureTarget,
    SphereTarget,
    Target,
)
from cbdsl.world.world import World

__all__ = [
    "ArmLookup",
    "ArmMasks",
    "MAX_TABLE_BYTES",
    "PARALLEL_MIN",
    "REACH_SLACK",
    "arm_chain",
    "arm_masks",
    "arm_mount",
    "point_depths",
]

#: Added to ``tolerance + r_cell`` [m]: the float32 end-effector positions and the
#: chords ``r_cell`` is read from are rounded by well under a micrometre.
REACH_SLACK = 1e-6

#: Link tests per call above which the marking kernel runs on all cores. Below it
#: one core is faster: on a shared two-core machine, waking the second thread
#: cost up to 8 ms in our measurements.
PARALLEL_MIN = 1 << 18

#: The largest tables :meth:`ArmLookup.build` makes [bytes] (the thesis grid's take 80 MiB).
MAX_TABLE_BYTES = 2 << 30

#: Cells per batch of link kinematics during a build (keeps the float64 buffer small).
_BUILD_CHUNK = 1 << 18

#: Version of the fixed obstacle cells stored beside a table; bump it when the
#: marking changes what they hold.
_FIXED_FORMAT = 1

_CARTESIAN = (PointTarget, LineTarget, BoxTarget, SphereTarget)


def arm_mount(robot: RobotModel) -> np.ndarray:
    """``T_base_manip``: the arm's base frame in the robot's base frame (4 × 4).

    For a robot without a mobile base, the arm's base frame in the world.
    """
    q = robot.configuration(base=(0.0, 0.0, 0.0)) if robot.base is not None else robot.neutral
    position, rotation = robot.arm_base_pose(q)
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = position
    return T


def arm_chain(robot: RobotModel) -> tuple[ArmChain, int]:
    """The robot's arm chain with the end effector among its points, and that point's index.

    The robot's own chain when the end-effector frame ends a link (all shipped
    robots); otherwise the chain with the end effector appended as one more point.
    """
    chain = robot.chain
    ee = robot.manip.ee or "ee"
    if ee in chain.point_names:
        return chain, chain.point_names.index(ee)
    model = robot.pinocchio_model
    frame = model.frames[robot.frame_id(ee)]
    joint_ids = [int(model.getJointId(name)) for name in chain.joints]
    if frame.parentJoint in joint_ids:
        joint = joint_ids.index(frame.parentJoint)
        offset = np.array(frame.placement.translation)
    else:
        base_frame = model.frames[robot.frame_id(robot.manip.base_frame or "")]
        if frame.parentJoint != base_frame.parentJoint:
            raise BindingError(
                f"the end effector {ee!r} of robot {robot.name} does not move with the arm's "
                "joints; the lookup tables need it on the arm chain"
            )
        joint = -1
        offset = np.array((base_frame.placement.inverse() * frame.placement).translation)
    extended = dataclasses.replace(
        chain,
        point_names=(*chain.point_names, ee),
        point_joint=np.append(chain.point_joint, joint).astype(np.int64),
        point_offset=np.ascontiguousarray(np.vstack([chain.point_offset, offset])),
    )
    return extended, chain.n_points


def _reach_factors(chain: ArmChain, grid: GridSpec) -> np.ndarray:
    """Per joint, the factor turning a neighbour chord into the half-cell bound (module doc)."""
    h = grid.spacing
    out = np.empty(grid.ndim)
    for k in range(grid.ndim):
        if chain.prismatic[k]:
            out[k] = 0.5
        else:
            out[k] = h[k] / (4.0 * math.sin(h[k] / 2.0))
    return out


def point_depths(chain: ArmChain) -> np.ndarray:
    """How many leading joints each chain point's position depends on.

    A point ``offset`` away in joint j's moved frame moves with joints 0…j,
    unless joint j is revolute and the offset lies on its axis: then joint j's
    rotation leaves it in place, and it is the point ``translation[j] +
    rotation[j]·offset`` of joint j−1's frame, and so on down the chain. A point
    on the arm's base moves with no joint. ("In place" up to rounding, ~1e-16 m.)
    """
    depth = []
    for m in range(chain.n_points):
        j = int(chain.point_joint[m])
        offset = np.asarray(chain.point_offset[m], dtype=float)
        while j >= 0 and not chain.prismatic[j]:
            off_axis = np.linalg.norm(np.cross(offset, chain.axis[j]))
            if off_axis > 1e-12 * max(1.0, float(np.linalg.norm(offset))):
                break
            offset = chain.translation[j] + chain.rotation[j] @ offset
            j -= 1
        depth.append(j + 1)
    return np.array(depth, dtype=np.int64)


def _block_stride(n_cells: int) -> int:
    """A stride coprime with the number of work blocks, near 0.618 of it (see the kernel)."""
    n_blocks = max(1, -(-n_cells // kernels.CHUNK_CELLS))
    stride = max(1, int(n_blocks * 0.6180339887))
    while math.gcd(stride, n_blocks) != 1:
        stride += 1
    return stride


def _check_grid(chain: ArmChain, grid: GridSpec) -> None:
    if grid.ndim != len(chain.joints):
        raise ParameterError(
            f"the arm grid has {grid.ndim} dimensions but the arm has {len(chain.joints)} "
            f"joints ({', '.join(chain.joints)})"
        )
    wide = [
        chain.joints[k]
        for k in range(grid.ndim)
        if not chain.prismatic[k] and grid.spacing[k] > math.pi
    ]
    if wide:
        raise ParameterError(
            f"arm grid cells of joint {wide[0]!r} are wider than 180°; use more cells"
        )


class ArmMasks(NamedTuple):
    """The arm's obstacle and goal cells at one base pose (bool arrays of the grid's shape)."""

    obstacles: np.ndarray
    goals: np.ndarray


@dataclass(frozen=True, eq=False)
class ArmLookup:
    """Lookup tables of one robot's arm over one joint grid (see the module docstring).

    Build with :meth:`build`. Cells are numbered in C order of ``grid.cells``
    (:meth:`flat_index`); the per-cell arrays are read-only, memory-mapped when
    loaded from the cache:

    * ``point_table`` (n_points, N, 3) float32 [m, manip-base frame]: point m
      (``point_names[m]``) at every cell centre; :attr:`points` is the (N,
      n_points, 3) view, :attr:`ee_positions` the end effector's row;
    * ``ee_voxel`` (N,) int32: the end effector's flat voxel index, −1 outside;
    * ``cell_reach`` (N,) float32: ``r_cell`` [m].

    Per link: ``link_pairs`` (L, 2) point indices, ``link_radii`` [m],
    ``base_links`` (exempt from base-body collisions), and per point
    ``point_depths`` (:func:`point_depths`). ``mount`` is ``T_base_manip``,
    ``base`` the robot's base (its body is an obstacle for the arm). ``key`` is
    the cache key; ``loaded`` says whether the tables came from the disk cache,
    ``cached`` whether the cache is used (under ``cache_root``, or
    :func:`~cbdsl.paths.cache_dir` when ``None``).
    """

    robot_name: str
    grid: GridSpec
    voxel_grid: VoxelGrid
    point_names: tuple[str, ...]
    link_pairs: np.ndarray = field(repr=False)
    link_radii: np.ndarray = field(repr=False)
    base_links: np.ndarray = field(repr=False)
    point_depths: np.ndarray = field(repr=False)
    ee_point: int
    mount: np.ndarray = field(repr=False)
    base: BaseSpec | None = field(repr=False)
    point_table: np.ndarray = field(repr=False)
    ee_voxel: np.ndarray = field(repr=False)
    cell_reach: np.ndarray = field(repr=False)
    key: str
    loaded: bool
    cached: bool
    cache_root: Path | None
    _memo: dict = field(default_factory=dict, repr=False)

    # -- building ------------------------------------------------------------------

    @classmethod
    def build(
        cls,
        robot: RobotModel,
        grid: GridSpec | None = None,
        voxel_grid: VoxelGrid | None = None,
        *,
        cache: bool | str | Path = True,
    ) -> ArmLookup:
        """The tables for ``robot``'s arm over ``grid`` (default: the Manip resource's grid).

        ``voxel_grid`` defaults to the robot file's ``voxels`` box, else the box of
        every link point over the grid (:func:`_voxel_setting`). With ``cache`` the tables
        are loaded from the disk cache when there, and stored there when computed:
        ``True`` for :func:`cbdsl.paths.cache_dir`, a folder for another cache,
        ``False`` for none.
        """
        root = None if isinstance(cache, bool) else Path(cache)
        grid = grid if grid is not None else robot.manip.grid_spec()
        explicit, fit_size = _voxel_setting(robot, voxel_grid)
        chain, ee_point = arm_chain(robot)
        _check_grid(chain, grid)
        pairs = np.ascontiguousarray(robot.link_point_pairs, dtype=np.int64)
        radii = np.asarray(robot.link_radii, dtype=np.float64)
        if explicit is not None:
            voxel_key = explicit.model_dump_json()
        else:
            voxel_key = f"fit cell {fit_size} auto {AUTO_CELL_SIZE} budget {AUTO_VOXEL_BUDGET}"
        key = table_key(robot, chain, pairs, radii, ee_point, grid, voxel_key)
        n, p = grid.size, chain.n_points
        table_bytes = n * (12 * p + 8)
        if table_bytes > MAX_TABLE_BYTES:
            raise ParameterError(
                f"the arm's lookup tables over {' × '.join(map(str, grid.cells))} cells would "
                f"take {table_bytes / 2**30:.1f} GiB (at most {MAX_TABLE_BYTES / 2**30:g} GiB)",
                hint="use fewer cells per joint",
            )
        spec = {
            "point_table": (np.dtype(np.float32), (p, n, 3)),
            "ee_voxel": (np.dtype(np.int32), (n,)),
            "cell_reach": (np.dtype(np.float32), (n,)),
            "voxels": (np.dtype(np.float64), (7,)),
        }
        use_cache = cache is not False
        arrays = load_tables(key, spec, root) if use_cache else None
        loaded = arrays is not None
        if arrays is None:
            arrays = _compute(chain, ee_point, grid, explicit, fit_size)
            if use_cache:
                vg = _voxels_from_array(arrays["voxels"])
                meta = {
                    "robot": robot.name,
                    "cells": list(grid.cells),
                    "voxel_cells": list(vg.cells),
                    "voxel_size": vg.cell_size,
                }
                save_tables(key, arrays, meta, root)
        voxel_grid = _voxels_from_array(arrays["voxels"])
        for array in arrays.values():
            if array.flags.writeable:
                array.flags.writeable = False
        base_links = np.array(
            [min(chain.point_joint[a], chain.point_joint[b]) <= 0 for a, b in pairs], dtype=bool
        )
        return cls(
            robot_name=robot.name,
            point_depths=point_depths(chain),
            grid=grid,
            voxel_grid=voxel_grid,
            point_names=chain.point_names,
            link_pairs=pairs,
            link_radii=radii,
            base_links=base_links,
            ee_point=ee_point,
            mount=arm_mount(robot),
            base=robot.base,
            point_table=arrays["point_table"],
            ee_voxel=arrays["ee_voxel"],
            cell_reach=arrays["cell_reach"],
            key=key,
            loaded=loaded,
            cached=use_cache,
            cache_root=root,
        )

    # -- shape and access ------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, ...]:
        """The joint grid's shape."""
        return self.grid.cells

    @property
    def size(self) -> int:
        """Number of joint cells."""
        return self.grid.size

    @property
    def nbytes(self) -> int:
        """Bytes held by the per-cell tables."""
        return self.point_table.nbytes + self.ee_voxel.nbytes + self.cell_reach.nbytes

    @property
    def points(self) -> np.ndarray:
        """Link end points [m, manip-base frame] at every cell centre: a (N, n_points, 3) view.

        Stored point-major (:attr:`point_table`, (n_points, N, 3)) so that one
        point of every cell is one contiguous float32 array.
        """
        return self.point_table.transpose(1, 0, 2)

    @property
    def link_depths(self) -> np.ndarray:
        """How many leading joints each link depends on (the deeper of its two points)."""
        d = self.point_depths
        return np.array([max(d[a], d[b]) for a, b in self.link_pairs], dtype=np.int64)

    def _link_lengths(self) -> np.ndarray:
        """Each link's greatest length [m] over the grid (memoised)."""
        hit = self._memo.get("lengths")
        if hit is None:
            out = []
            for link, (a, b) in enumerate(self.link_pairs):
                prefixes = math.prod(self.shape[: self.link_depths[link]])
                step = self.size // prefixes
                d = self.point_table[b, ::step].astype(float) - self.point_table[a, ::step]
                out.append(float(np.sqrt(np.max(np.einsum("ij,ij->i", d, d)))))
            hit = np.array(out)
            self._memo["lengths"] = hit
        return hit

    @property
    def ee_positions(self) -> np.ndarray:
        """End-effector position [m, manip-base frame] at every cell centre, (N, 3) float32."""
        return self.point_table[self.ee_point]

    def reach_figures(self) -> tuple[float, float]:
        """``(median r_cell, reach)`` [m]: how far the hand moves within a typical cell, and
        the farthest the hand gets from the arm's base frame's origin (memoised)."""
        hit = self._memo.get("reach_figures")
        if hit is None:
            ee = np.asarray(self.ee_positions, dtype=np.float64)
            reach = float(np.sqrt(np.max(np.einsum("ij,ij->i", ee, ee), initial=0.0)))
            hit = (float(np.median(np.asarray(self.cell_reach))), reach)
            self._memo["reach_figures"] = hit
        return hit

    def flat_index(self, cell: Sequence[int]) -> int:
        """The flat number of the cell with grid index ``cell``."""
        return int(np.ravel_multi_index(tuple(int(i) for i in cell), self.shape))

    def link_segments(self, cell: Sequence[int]) -> np.ndarray:
        """Each link's end points at the centre of ``cell`` [m, manip-base frame]: (L, 2, 3)."""
        return np.asarray(self.point_table[:, self.flat_index(cell)], dtype=float)[self.link_pairs]

    # -- obstacles -------------------------------------------------------------------

    def obstacle_cells(
        self, voxels: ArrayLike, *, link_masks: Sequence[int] | None = None
    ) -> np.ndarray:
        """Cells with a link through an occupied voxel (bool, the grid's shape).

        ``voxels`` is one mask of the voxel grid's shape, tested against every
        link, or a stack of masks ``(M, *voxel_grid.cells)``; with a stack of one
        mask per link, link l is tested against mask l. ``link_masks[l]`` says
        which mask link l is tested against (−1: not tested). Each mask must be
        inflated by its links' radii (plus :data:`~cbdsl.cspace.arm_voxels.POINT_SLACK`).
        """
        masks = np.asarray(voxels, dtype=bool)
        cells = tuple(self.voxel_grid.cells)
        n_links = len(self.link_pairs)
        if masks.shape == cells:
            masks = masks[None]
            default = [0] * n_links
        elif masks.ndim == 4 and masks.shape[1:] == cells:
            default = list(range(n_links)) if masks.shape[0] == n_links else None
        else:
            raise ParameterError(
                f"voxel masks must have shape {cells} or (M, {', '.join(map(str, cells))}), "
                f"not {masks.shape}"
            )
        if link_masks is None:
            if default is None:
                raise ParameterError(
                    f"{masks.shape[0]} voxel masks for {n_links} links: say which mask each "
                    "link is tested against (link_masks)"
                )
            link_masks = default
        which = np.asarray(link_masks, dtype=np.int64)
        if which.shape != (n_links,) or np.any(which < -1) or np.any(which >= masks.shape[0]):
            raise ParameterError(
                f"link_masks needs one entry per link ({n_links}), each −1 or a mask index "
                f"below {masks.shape[0]}; got {list(link_masks)}"
            )
        out = np.zeros(self.size, dtype=bool)
        self._mark(masks, which, out)
        return out.reshape(self.shape)

    def _mark(self, masks: np.ndarray, which: np.ndarray, out: np.ndarray) -> None:
        """Set ``out`` (flat) where link l passes an occupied voxel of ``masks[which[l]]``.

        Link l depends on the first ``link_depths[l]`` joints only, so it is tested
        once per cell of that sub-grid (32 times for the thesis arm's shoulder
        link, not 1,048,576) and the result spread over the remaining joints.
        Links are tested shallow to deep, and cells already marked are skipped.
        """
        occupied = [bool(masks[m].any()) for m in range(masks.shape[0])]
        used = [m for m in set(which.tolist()) if m >= 0 and occupied[m]]
        if not used:
            return
        u8 = np.ascontiguousarray(masks).view(np.uint8)
        # one distance field for all masks: that of their union bounds each one's
        union = u8[used[0]] if len(used) == 1 else np.bitwise_or.reduce(u8[used], axis=0)
        shape = tuple(-(-n // kernels.BLOCK) for n in self.voxel_grid.cells)
        blocks = np.empty(shape, dtype=np.int16)
        kernels.block_distances(np.ascontiguousarray(union), blocks)
        origin = self.voxel_grid.lower
        size = float(self.voxel_grid.cell_size)
        for link in np.argsort(self.link_depths, kind="stable"):
            m = int(which[link])
            if m < 0 or not occupied[m]:
                continue
            prefixes = math.prod(self.shape[: self.link_depths[link]])
            view = out.reshape(prefixes, self.size // prefixes)
            skip = view.all(axis=1)
            if skip.all():
                continue
            a, b = (int(v) for v in self.link_pairs[link])
            anchor = a if self.point_depths[a] <= self.point_depths[b] else b
            groups = math.prod(self.shape[: self.point_depths[anchor]])
            hits = np.zeros(prefixes, dtype=bool)
            args = (
                self.point_table,
                a,
                b,
                anchor,
                self._link_lengths()[link] / size,
                u8[m],
                blocks,
                origin,
                size,
                self.size // prefixes,
                prefixes // groups,
            )
            if prefixes - int(np.count_nonzero(skip)) >= PARALLEL_MIN:
                kernels.link_hits_parallel(*args, _block_stride(groups), skip, hits)
            else:
                kernels.link_hits(*args, skip, hits)
            view |= hits[:, None]

    def _radius_groups(self) -> tuple[list[float], np.ndarray]:
        """The distinct link radii [m], and each link's index among them."""
        radii = sorted(set(self.link_radii.tolist()))
        return radii, np.array([radii.index(r) for r in self.link_radii.tolist()], np.int64)

    def fixed_obstacle_cells(
        self,
        floor: float = 0.0,
        ceiling: float = math.inf,
        *,
        self_collision: bool = True,
    ) -> np.ndarray:
        """Cells blocked whatever the base pose: a link in the floor, ceiling or base body.

        ``floor`` and ``ceiling`` are world heights [m]; ``self_collision`` adds the
        robot's base body (links with an end on the arm's base or its first joint's
        body are exempt: they stand on it). Memoised, and kept beside the table in
        the disk cache; read-only, the grid's shape.
        """
        key = ("fixed", float(floor), float(ceiling), bool(self_collision))
        version = (_FIXED_FORMAT, tuple(self.link_radii.tolist()), *key)
        name = "fixed-" + hashlib.sha256(repr(version).encode()).hexdigest()[:16]
        hit = self._memo.get(key)
        if hit is None and self.cached:
            hit = load_derived(self.key, name, np.dtype(bool), self.shape, self.cache_root)
        if hit is not None:
            hit.flags.writeable = False
            self._memo[key] = hit
            return hit
        if len(self.link_pairs) == 0:  # an arm without link capsules meets nothing
            out = np.zeros(self.shape, dtype=bool)
            out.flags.writeable = False
            self._memo[key] = out
            return out
        fixed = FixedVoxels(
            self.voxel_grid,
            self.mount,
            float(floor),
            float(ceiling),
            self.base if self_collision else None,
        )
        radii, group = self._radius_groups()
        masks, which = [], np.empty(len(self.link_pairs), np.int64)
        for g, radius in enumerate(radii):
            planes, body = fixed.masks(radius)
            links = np.flatnonzero(group == g)
            masks.append(planes)
            which[links[self.base_links[links]]] = len(masks) - 1
            if body is not None:
                masks.append(planes | body)
            which[links[~self.base_links[links]]] = len(masks) - 1
        out = np.zeros(self.size, dtype=bool)
        self._mark(np.stack(masks), which, out)
        out = out.reshape(self.shape)
        out.flags.writeable = False
        self._memo[key] = out
        if self.cached:
            save_derived(self.key, name, out, self.cache_root)
        return out

    def prepare(self, floor: float = 0.0, ceiling: float = math.inf) -> None:
        """Make what every :meth:`world_obstacle_cells` of a world with these bounds [m]
        needs and keeps: the fixed obstacle cells and the voxels in reach (start-up work)."""
        self.fixed_obstacle_cells(floor, ceiling)
        self._reach_ball()

    def _reach_ball(self) -> np.ndarray:
        """Voxels a link can pass through at all: centres within reach + half a diagonal."""
        hit = self._memo.get("reach")
        if hit is None:
            pts = np.asarray(self.point_table).reshape(-1, 3)
            reach = float(np.sqrt(np.max(np.einsum("ij,ij->i", pts, pts), initial=0.0)))
            vg = self.voxel_grid
            axes = [vg.centres(a) ** 2 for a in range(3)]
            d2 = axes[0][:, None, None] + axes[1][None, :, None] + axes[2][None, None, :]
            hit = d2 <= (reach + vg.half_diagonal + POINT_SLACK) ** 2
            self._memo["reach"] = hit
        return hit

    def world_obstacle_cells(
        self,
        world: World,
        base_pose: ArrayLike,
        *,
        bounds: bool = True,
        self_collision: bool = True,
    ) -> np.ndarray:
        """Obstacle cells at ``base_pose`` ``(x [m], y [m], θ [rad])`` in ``world``.

        The world's obstacles, its walls, floor and ceiling (with ``bounds``) and
        the robot's base body (with ``self_collision``), each link tested against
        obstacles grown by its own radius. Returns a new bool array of the grid's shape.
        """
        b = world.bounds
        if bounds:
            fixed = self.fixed_obstacle_cells(b.z[0], b.z[1], self_collision=self_collision)
        else:
            fixed = self.fixed_obstacle_cells(-math.inf, math.inf, self_collision=self_collision)
        out = fixed.reshape(-1).copy()
        radii, group = self._radius_groups()
        if not radii:
            return out.reshape(self.shape)
        masks = world_masks(world, base_pose, self.mount, self.voxel_grid, radii, bounds=bounds)
        ball = self._reach_ball()
        for mask in masks:
            mask &= ball
        self._mark(np.stack(masks), group, out)
        return out.reshape(self.shape)

    # -- goals -----------------------------------------------------------------------

    def _target_args(self, target: CartesianTarget, base_pose: ArrayLike) -> tuple:
        """The kernels' description of a target seen from ``base_pose``."""
        T = manip_in_world(base_pose, self.mount)
        zero = np.zeros(3)
        if isinstance(target, PointTarget):
            p = target.bounds[0]
            shape = (0, p, p, 0.0, zero, zero)
        elif isinstance(target, LineTarget):
            shape = (0, target.start, target.end, 0.0, zero, zero)
        elif isinstance(target, SphereTarget):
            shape = (0, target.centre, target.centre, float(target.radius), zero, zero)
        elif isinstance(target, BoxTarget):
            lo, hi = target.bounds
            shape = (1, zero, zero, 0.0, lo, hi)
        else:
            raise _not_cartesian(target)
        kind, a, b, radius, lo, hi = shape
        return (
            self.ee_positions,
            np.ascontiguousarray(T[:3, :3]),
            np.ascontiguousarray(T[:3, 3]),
            kind,
            np.asarray(a, dtype=float),
            np.asarray(b, dtype=float),
            radius,
            np.asarray(lo, dtype=float),
            np.asarray(hi, dtype=float),
        )

    def ee_distances(self, target: CartesianTarget, base_pose: ArrayLike) -> np.ndarray:
        """Distance [m] from each cell centre's end effector to ``target`` (world frame).

        The target is a point, line, box or sphere; the base at ``base_pose``.
        Returns float64 of the grid's shape.
        """
        out = np.empty(self.size)
        kernels.ee_distances(*self._target_args(target, base_pose), out)
        return out.reshape(self.shape)

    def goal_cells(
        self,
        target: Target,
        base_pose: ArrayLike | None = None,
        tolerance: float | None = None,
    ) -> np.ndarray:
        """Goal cells for a Cartesian target seen from ``base_pose``, or a joint posture.

        Cartesian (point, line, box, sphere): the cells whose centre's end effector
        lies within ``tolerance + r_cell`` [m] of the target (``tolerance``
        defaults to the target's own, else 0); for a point with an ``approach``, of
        those the cells whose approach axis is within the angle window
        (:func:`~cbdsl.cspace.approach.approach_cells`). Posture: :meth:`posture_cells`
        with ``tolerance`` [rad] (default 0). Bool array of the grid's shape.
        """
        if isinstance(target, PostureTarget):
            joints = target.joints(self.robot_name)
            return self.posture_cells(joints, 0.0 if tolerance is None else tolerance)
        if not isinstance(target, _CARTESIAN):
            raise _not_cartesian(target)
        if base_pose is None:
            raise ParameterError(f"a {target.kind} target needs the base pose it is seen from")
        tol = tolerance if tolerance is not None else (target.tolerance or 0.0)
        if not (math.isfinite(tol) and tol >= 0.0):
            raise ParameterError(f"tolerance must be a finite distance ≥ 0 [m], not {tol}")
        out = np.empty(self.size, dtype=bool)
        args = self._target_args(target, base_pose)
        kernels.ee_within(*args, float(tol) + REACH_SLACK, self.cell_reach, out)
        goals = out.reshape(self.shape)
        if isinstance(target, PointTarget) and target.approach is not None:
            from cbdsl.cspace.approach import approach_cells

            R = args[1]  # the manip-base frame's rotation in the world
            approach_cells(self, goals, R.T @ target.approach_axis, target.approach_tolerance)
        return goals

    def posture_cells(self, joints: ArrayLike, tolerance: float = 0.0) -> np.ndarray:
        """The cell holding the posture ``joints`` [rad], and cells within ``tolerance``.

        A cell is added when its centre lies within ``tolerance`` [rad] of the
        posture in every joint. Raises :class:`~cbdsl.errors.BindingError` when
        the posture has the wrong length or lies outside the grid.
        """
        q = np.asarray(joints, dtype=float).reshape(-1)
        if q.shape != (self.grid.ndim,):
            raise BindingError(
                f"a posture for this arm has {self.grid.ndim} joint values, not {q.size}",
                expected=(f"{self.grid.ndim} joint angles",),
            )
        if not (math.isfinite(tolerance) and tolerance >= 0.0):
            raise ParameterError(f"tolerance must be a finite angle ≥ 0 [rad], not {tolerance}")
        if not (np.all(np.isfinite(q)) and self.grid.contains(q)):
            deg = ", ".join(f"{math.degrees(v):g}" for v in q)
            ranges = ", ".join(
                f"{math.degrees(lo):g}–{math.degrees(hi):g}°"
                for lo, hi in zip(self.grid.lower, self.grid.upper, strict=True)
            )
            raise BindingError(f"posture ({deg})° lies outside the arm's grid ({ranges})")
        near = np.ones(self.shape, dtype=bool)
        for k in range(self.grid.ndim):
            c = self.grid.lower[k] + (np.arange(self.shape[k]) + 0.5) * self.grid.spacing[k]
            shape = [1] * self.grid.ndim
            shape[k] = self.shape[k]
            near &= (np.abs(c - q[k]) <= tolerance).reshape(shape)
        near[self.grid.cell_of(q)] = True
        return near

    # -- the thesis's table: voxel → cells ----------------------------------------------

    def _csr(self) -> tuple[np.ndarray, np.ndarray]:
        hit = self._memo.get("csr")
        if hit is None:
            n_vox = self.voxel_grid.size
            indptr = np.empty(n_vox + 1, dtype=np.int64)
            cells = np.empty(int(np.count_nonzero(np.asarray(self.ee_voxel) >= 0)), np.int64)
            kernels.csr_by_voxel(np.asarray(self.ee_voxel), n_vox, indptr, cells)
            indptr.flags.writeable = False
            cells.flags.writeable = False
            hit = (indptr, cells)
            self._memo["csr"] = hit
        return hit

    def ee_cells(self, voxel: Sequence[int]) -> np.ndarray:
        """Flat numbers of the cells whose end effector lies in voxel ``(i, j, k)`` (Table 5.1)."""
        v = tuple(int(i) for i in voxel)
        if len(v) != 3 or not all(
            0 <= i < n for i, n in zip(v, self.voxel_grid.cells, strict=True)
        ):
            raise ParameterError(
                f"a voxel index is (i, j, k) within {self.voxel_grid.cells}, not {tuple(voxel)}"
            )
        indptr, cells = self._csr()
        flat = int(np.ravel_multi_index(v, self.voxel_grid.cells))
        return cells[indptr[flat] : indptr[flat + 1]]

    def ee_mask(self, voxels: ArrayLike) -> np.ndarray:
        """Cells whose end effector lies in an occupied voxel of ``voxels`` (the grid's shape).

        With :func:`~cbdsl.cspace.voxels.goal_voxels` this is the thesis's goal
        mapping (no ``r_cell`` margin; :meth:`goal_cells` is the one that never
        loses a goal).
        """
        mask = np.asarray(voxels, dtype=bool)
        if mask.shape != tuple(self.voxel_grid.cells):
            raise ParameterError(
                f"a voxel mask has shape {self.voxel_grid.cells}, not {mask.shape}"
            )
        v = np.asarray(self.ee_voxel)
        out = np.zeros(self.size, dtype=bool)
        inside = v >= 0
        out[inside] = mask.reshape(-1)[v[inside]]
        return out.reshape(self.shape)


def _not_cartesian(target: object) -> BindingError:
    kind = getattr(target, "kind", type(target).__name__)
    return BindingError(
        f"the arm's goals are points, lines, boxes, spheres or postures, not a {kind} target",
        expected=("a point, line, box, sphere or joints_deg target",),
    )


def _voxel_setting(
    robot: RobotModel, voxel_grid: VoxelGrid | None
) -> tuple[VoxelGrid | None, float | None]:
    """The voxel map a build uses: an explicit grid, or ``None`` and the cell size to fit.

    ``voxel_grid`` when given; else the robot file's ``voxels`` box; else ``None``
    (fit to the points, :func:`~cbdsl.cspace.voxels.fit_voxel_grid`), with the file's
    ``cell_size`` when it gives one (``None``: sized by the voxel budget).
    """
    if voxel_grid is not None:
        return voxel_grid, None
    setting = robot.manip.voxels
    if setting is None:
        return None, None
    if setting.lower is not None:
        return VoxelGrid(
            cells=setting.cells, cell_size=setting.cell_size, origin=setting.lower
        ), None
    return None, float(setting.cell_size)


def _voxels_array(grid: VoxelGrid) -> np.ndarray:
    return np.array([*grid.cells, grid.cell_size, *grid.origin], dtype=np.float64)


def _voxels_from_array(values: np.ndarray) -> VoxelGrid:
    v = np.asarray(values, dtype=float)
    return VoxelGrid(
        cells=tuple(int(c) for c in np.rint(v[:3])),
        cell_size=float(v[3]),
        origin=tuple(float(c) for c in v[4:7]),
    )


def _fitted(lo: np.ndarray, hi: np.ndarray, cell_size: float | None) -> VoxelGrid:
    """The voxel box round the points box ``[lo, hi]``, within the voxel budget."""
    vg = fit_voxel_grid(lo, hi, cell_size)
    if vg.size > MAX_VOXEL_CELLS:
        raise ParameterError(
            f"the arm's voxel map at {cell_size:g} m would have {vg.size:,} voxels "
            f"({' × '.join(map(str, vg.cells))}), over the budget of {MAX_VOXEL_CELLS:,}",
            hint="give resources.Manip.voxels a larger cell_size, or drop it (sized to fit)",
        )
    return vg


def _compute(
    chain: ArmChain,
    ee_point: int,
    grid: GridSpec,
    voxel_grid: VoxelGrid | None,
    cell_size: float | None,
) -> dict[str, np.ndarray]:
    """The per-cell tables by batch kinematics of every cell centre.

    Without ``voxel_grid`` the voxel map is fitted to the stored link points
    (``cell_size`` as :func:`_fitted` takes it); the end effector's voxel is read
    from its stored (float32) position.
    """
    n, p, nd = grid.size, chain.n_points, grid.ndim
    table = np.empty((p, n, 3), dtype=np.float32)
    chunk = min(n, _BUILD_CHUNK)
    q = np.empty((chunk, nd))
    buf = np.empty((chunk, p, 3))
    lower = np.array(grid.lower, dtype=float)
    spacing = np.ascontiguousarray(grid.spacing, dtype=float)
    cells = np.array(grid.cells, dtype=np.int64)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for start in range(0, n, chunk):
        m = min(chunk, n - start)
        kernels.cell_centres(start, lower, spacing, cells, q[:m])
        chain.points(q[:m], out=buf[:m])
        kernels.store_table(buf[:m], start, table, lo, hi)
    if voxel_grid is None:
        voxel_grid = _fitted(lo, hi, cell_size)
    ee_voxel = np.empty(n, dtype=np.int32)
    kernels.voxel_indices(
        table[ee_point],
        voxel_grid.lower,
        float(voxel_grid.cell_size),
        np.array(voxel_grid.cells, dtype=np.int64),
        ee_voxel,
    )
    reach = np.empty(n, dtype=np.float32)
    kernels.cell_reach(table[ee_point], cells, _reach_factors(chain, grid), reach)
    return {
        "point_table": table,
        "ee_voxel": ee_voxel,
        "cell_reach": reach,
        "voxels": _voxels_array(voxel_grid),
    }


def arm_masks(
    lookup: ArmLookup,
    world: World,
    base_pose: ArrayLike,
    target: Target | str | None = None,
    *,
    tolerance: float | None = None,
    bounds: bool = True,
    self_collision: bool = True,
) -> ArmMasks:
    """The arm's obstacle and goal cells at ``base_pose`` in ``world``: what H^Manip relaxes.

    ``target`` is a target model or a world target's name (``None``: no goal
    cells). Goal cells that are obstacle cells are dropped, so the goals may be
    empty (the target is out of reach, or only reachable through obstacles). See
    :meth:`ArmLookup.world_obstacle_cells` and :meth:`ArmLookup.goal_cells`.
    """
    obstacles = lookup.world_obstacle_cells(
        world, base_pose, bounds=bounds, self_collision=self_collision
    )
    if target is None:
        goals = np.zeros(lookup.shape, dtype=bool)
    else:
        model = world.target(target) if isinstance(target, str) else target
        goals = lookup.goal_cells(model, base_pose, tolerance)
        goals &= ~obstacles
    return ArmMasks(obstacles, goals)
