"""Can the hand reach a Cartesian target from anywhere the base can go? A bind-time check.

A mobile manipulator's hand reaches a point when some base position the base
can drive to puts the point in the arm's workspace. The base turns freely, so
what matters of the workspace is rotation-invariant: the set of (ρ, z) — the
hand's horizontal distance from the base's centre and its height — over every
arm cell. :class:`WorkspaceProfile` holds that set as an occupancy on 1 cm bins,
grown by what the cell centres miss: the hand moves up to ``r_cell`` within its
cell (the arm tables' ``cell_reach``, per cell), the base stands anywhere in a
free base cell (half its diagonal, in ρ only), and the target's tolerance.

:func:`check_reach` then asks, for points sampled over the target (the point; a
line every centimetre; a box's or ball's grid), whether any free base cell
connected to the start puts one of them inside the profile. With the slack
this is a **necessary** condition: a target it rejects is certainly out of
reach (too high or low, or too far from anywhere the base can stand: inside a
large obstacle, beyond the walls); one it accepts may still need the search
of the arm's field to find a way there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cbdsl.world.targets import BoxTarget, LineTarget, PointTarget, SphereTarget

__all__ = [
    "ReachVerdict",
    "WorkspaceProfile",
    "check_reach",
    "reachable_base_positions",
    "target_samples",
]

#: Bin size of the (ρ, z) occupancy [m].
BIN = 0.01
#: At most this many points are sampled over a target.
MAX_SAMPLES = 512


@dataclass(frozen=True)
class WorkspaceProfile:
    """Where the hand can be relative to the base, whatever its heading: (ρ, z) occupancy.

    ``occupied[i, j]`` covers ρ in ``[i·bin, (i+1)·bin)`` and z in
    ``[z0 + j·bin, z0 + (j+1)·bin)`` [m, base frame].
    """

    occupied: np.ndarray
    z0: float
    bin: float

    @classmethod
    def from_positions(
        cls,
        positions: np.ndarray,
        reach: np.ndarray | float = 0.0,
        grow_rho: float = 0.0,
        grow_z: float = 0.0,
        bin_size: float = BIN,
    ) -> WorkspaceProfile:
        """The profile of hand ``positions`` (N, 3) [m, base frame].

        Each position stands for a ball of radius ``reach`` [m] (per position, or
        one for all: how far the hand moves within its arm cell); the whole is
        then grown by ``grow_rho`` in ρ and ``grow_z`` in z [m].
        """
        p = np.asarray(positions, dtype=float).reshape(-1, 3)
        radius = np.broadcast_to(np.asarray(reach, dtype=float), (len(p),))
        bins = np.ceil(radius / bin_size).astype(np.int64)
        g_rho, g_z = (int(np.ceil(g / bin_size)) for g in (grow_rho, grow_z))
        margin = int(bins.max()) + max(g_rho, g_z) + 1
        rho = np.hypot(p[:, 0], p[:, 1])
        z0 = float(p[:, 2].min()) - margin * bin_size
        i = np.floor(rho / bin_size).astype(np.int64)
        j = np.floor((p[:, 2] - z0) / bin_size).astype(np.int64)
        shape = (int(i.max()) + margin + 1, int(j.max()) + margin + 1)
        occupied = np.zeros(shape, dtype=bool)
        for k in np.unique(bins):
            layer = np.zeros(shape, dtype=bool)
            pick = bins == k
            layer[i[pick], j[pick]] = True
            occupied |= _grow(layer, (int(k), int(k)))
        return cls(_grow(occupied, (g_rho, g_z)), z0, bin_size)

    def contains(self, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Whether each (ρ, z) [m] lies in the (grown) workspace."""
        i = np.floor(np.asarray(rho) / self.bin).astype(np.int64)
        j = np.floor((np.asarray(z) - self.z0) / self.bin).astype(np.int64)
        inside = (i >= 0) & (i < self.occupied.shape[0]) & (j >= 0) & (j < self.occupied.shape[1])
        out = np.zeros(np.shape(i), dtype=bool)
        out[inside] = self.occupied[i[inside], j[inside]]
        return out

    def heights(self) -> tuple[float, float]:
        """The lowest and highest hand height [m, base frame], slack included."""
        cols = np.flatnonzero(self.occupied.any(axis=0))
        return self.z0 + cols[0] * self.bin, self.z0 + (cols[-1] + 1) * self.bin

    def radii_at(self, z: float) -> tuple[float, float] | None:
        """The nearest and farthest hand distance from the base's centre at height ``z`` [m]."""
        j = int(np.floor((z - self.z0) / self.bin))
        if not 0 <= j < self.occupied.shape[1]:
            return None
        rows = np.flatnonzero(self.occupied[:, j])
        if not len(rows):
            return None
        return rows[0] * self.bin, (rows[-1] + 1) * self.bin


def _shift(a: np.ndarray, k: int, axis: int) -> np.ndarray:
    """``a`` moved by ``k`` bins along ``axis``, zero-filled."""
    out = np.zeros_like(a)
    src, dst = [slice(None)] * a.ndim, [slice(None)] * a.ndim
    src[axis], dst[axis] = (
        (slice(None, -k), slice(k, None)) if k > 0 else (slice(-k, None), slice(None, k))
    )
    out[tuple(dst)] = a[tuple(src)]
    return out


def _grow(mask: np.ndarray, cells: tuple[int, ...]) -> np.ndarray:
    """``mask`` dilated by ``cells[axis]`` bins along each axis (a box structuring element)."""
    out = mask.copy()
    for axis, n in enumerate(cells):
        src = out.copy()
        for k in range(1, n + 1):
            out |= _shift(src, k, axis) | _shift(src, -k, axis)
    return out


def target_samples(target, spacing: float = BIN) -> np.ndarray:
    """Points [m, world] over a Cartesian target: (n, 3), at most :data:`MAX_SAMPLES`."""
    if isinstance(target, PointTarget):
        return np.array([target.point], dtype=float)
    if isinstance(target, LineTarget):
        a, b = np.array(target.start, dtype=float), np.array(target.end, dtype=float)
        n = int(np.clip(np.ceil(np.linalg.norm(b - a) / spacing), 1, MAX_SAMPLES - 1)) + 1
        return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    if isinstance(target, BoxTarget | SphereTarget):
        lo, hi = (np.asarray(v, dtype=float) for v in target.bounds)
        per_axis = int(np.clip(np.ceil((hi - lo).max() / spacing) + 1, 2, 8))
        axes = [np.linspace(lo[k], hi[k], per_axis) for k in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        if isinstance(target, SphereTarget):
            grid = grid[np.linalg.norm(grid - target.centre, axis=1) <= target.radius]
            grid = np.vstack([target.centre[None, :], grid])
        return grid
    raise TypeError(f"not a Cartesian target: {type(target).__name__}")


def reachable_base_positions(
    obstacles: np.ndarray, centres: np.ndarray, start_cell: tuple[int, int]
) -> np.ndarray:
    """Centres [m] of the free base cells connected to ``start_cell`` (4-neighbours), (m, 2).

    ``obstacles`` is the base map's (nx, ny) mask, ``centres`` the (nx, ny, 2)
    cell centres. A start in an obstacle cell still counts itself.
    """
    from cbdsl.cspace.base import connected_cells  # numba: not for `cbdsl check`

    free = ~np.asarray(obstacles, dtype=bool)
    free[start_cell] = True  # a start in an obstacle cell still counts itself
    return centres[connected_cells(free, start_cell)]


@dataclass(frozen=True)
class ReachVerdict:
    """The answer of :func:`check_reach`, with what an error message needs when it is no."""

    reachable: bool
    heights: tuple[float, float]
    target_heights: tuple[float, float]
    radii: tuple[float, float] | None
    nearest_base: float


def check_reach(
    profile: WorkspaceProfile, samples: np.ndarray, bases: np.ndarray, base_height: float
) -> ReachVerdict:
    """Whether a base at one of ``bases`` [m] puts one of ``samples`` [m] within ``profile``.

    ``base_height`` [m]: the height of the base frame (the profile's z origin) in the world.
    """
    z = samples[:, 2] - base_height
    d = np.linalg.norm(samples[:, None, :2] - bases[None, :, :2], axis=-1)
    hit = profile.contains(d, np.broadcast_to(z[:, None], d.shape))
    lo, hi = profile.heights()
    z_mid = float(np.median(z))
    return ReachVerdict(
        reachable=bool(hit.any()),
        heights=(lo + base_height, hi + base_height),
        target_heights=(float(samples[:, 2].min()), float(samples[:, 2].max())),
        radii=profile.radii_at(z_mid),
        nearest_base=float(d.min()) if d.size else float("inf"),
    )
