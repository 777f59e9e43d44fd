"""What the arm's voxel map cannot see: obstacles a link may meet outside its box.

The arm's obstacle cells come from voxel masks in the manipulator-base frame
(:mod:`cbdsl.cspace.arm`). A map fitted to the arm's reach (the default,
:func:`~cbdsl.cspace.voxels.fit_voxel_grid`) holds every link point of every joint
cell with a voxel to spare, and then nothing a link can touch is invisible: the
point of a link nearest an obstacle lies in a voxel of the map, and that voxel is
marked (obstacles are voxelised grown by the link's radius, wherever they lie).
A box set in the robot file (``resources.Manip.voxels``) may cut the reach, and
a link point outside the box meets nothing the map holds.

:func:`unseen_obstacles` names, for such a box, every obstacle (and the floor or
ceiling) that a link might meet outside it from somewhere the base can stand. It
is conservative: it may name an obstacle the arm in fact never meets there, never
the other way round. Hand targets are not its business: goal cells come from the
hand's exact position at each cell centre, not from voxels, so a target is never
hidden by the map (one no configuration reaches is refused by
:mod:`cbdsl.cspace.reach`'s check).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cbdsl.geometry import polygon
from cbdsl.world.world import World

__all__ = ["Unseen", "reach_box", "unseen_obstacles"]


@dataclass(frozen=True)
class Unseen:
    """An obstacle the arm's map may miss: its name (``"floor"``, ``"ceiling"`` for the
    bounds), its heights [m, world], and why, in words."""

    name: str
    z: tuple[float, float]
    why: str


def reach_box(points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The box ``(lower, upper)`` [m] of link points ``(…, 3)`` [m, manip-base frame]."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    return pts.min(axis=0), pts.max(axis=0)


def _z_slabs(
    reach: tuple[np.ndarray, np.ndarray], box: tuple[np.ndarray, np.ndarray], radius: float
) -> list[tuple[float, float, str]]:
    """Height ranges [m, manip-base frame] where a link can be and the box is not."""
    (lo, hi), (blo, bhi) = reach, box
    slabs = []
    if lo[2] < blo[2]:
        slabs.append((lo[2] - radius, blo[2], "below"))
    if hi[2] > bhi[2]:
        slabs.append((bhi[2], hi[2] + radius, "above"))
    return slabs


def unseen_obstacles(
    world: World,
    points: ArrayLike,
    radius: float,
    box: tuple[ArrayLike, ArrayLike],
    mount: ArrayLike,
    bases: ArrayLike,
    slack: float = 0.0,
) -> list[Unseen]:
    """Obstacles a link may meet outside the voxel box, from any of the ``bases``.

    ``points`` are the arm's link points over its grid and ``box`` the voxel map's
    ``(lower, upper)`` corners, both [m, manip-base frame]; ``radius`` [m] is the
    largest link radius, ``mount`` the 4 × 4 ``T_base_manip`` and ``bases`` the
    ``(n, 2)`` positions [m] the base can stand at, each standing for a cell ``slack``
    [m] wide (added to horizontal distances only). Empty when the box holds every
    link point.
    """
    reach = reach_box(points)
    lo, hi = reach
    blo, bhi = (np.asarray(v, dtype=float) for v in box)
    if np.all(lo >= blo) and np.all(hi <= bhi):
        return []
    T = np.asarray(mount, dtype=float)
    vertical = math.isclose(float(T[2, 2]), 1.0, abs_tol=1e-9)
    mz = float(T[2, 3])
    # how far out the arm reaches horizontally from the base's centre [m]
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    in_base = pts @ T[:3, :3].T + T[:3, 3]
    rho = float(np.sqrt(np.max(np.einsum("ij,ij->i", in_base[:, :2], in_base[:, :2]))))
    sideways = bool(np.any(lo[:2] < blo[:2]) or np.any(hi[:2] > bhi[:2])) or not vertical
    zl, zh = float(in_base[:, 2].min()) - radius, float(in_base[:, 2].max()) + radius
    slabs = [] if not vertical else _z_slabs((lo, hi), (blo, bhi), radius)
    positions = np.asarray(bases, dtype=float).reshape(-1, 2)
    out: list[Unseen] = []

    def blind(z0: float, z1: float) -> str | None:
        """Why heights ``[z0, z1]`` [m, world] may hold a link the box misses, or ``None``."""
        for s0, s1, where in slabs:
            if z0 <= s1 + mz and z1 >= s0 + mz:
                edge = (blo[2] if where == "below" else bhi[2]) + mz
                return (
                    f"the arm reaches heights {zl:.2f}–{zh:.2f} m, and its voxel map holds nothing "
                    f"{where} {edge:.2f} m"
                )
        if sideways and z0 <= zh and z1 >= zl:
            return (
                f"the arm reaches {rho:.2f} m from the base's centre at heights "
                f"{zl:.2f}–{zh:.2f} m, past the sides of its voxel map"
            )
        return None

    for name, ob in world.obstacles.items():
        why = blind(ob.z_min, ob.z_max)
        if why is None:
            continue
        d = float(np.min(polygon.distance(ob.footprint, positions), initial=math.inf))
        if d <= rho + radius + slack:
            out.append(Unseen(name, (ob.z_min, ob.z_max), why))
    b = world.bounds
    z0, z1 = b.z
    for name, band in (("floor", (-math.inf, z0)), ("ceiling", (z1, math.inf))):
        why = blind(*band)
        if why is not None:
            out.append(Unseen(name, band, why))
    (x0, x1), (y0, y1) = b.x, b.y
    inner = np.stack(
        [positions[:, 0] - x0, x1 - positions[:, 0], positions[:, 1] - y0, y1 - positions[:, 1]]
    )
    why = blind(-math.inf, math.inf)
    if why is not None and positions.size and float(inner.min()) <= rho + radius + slack:
        out.append(Unseen("walls", (-math.inf, math.inf), why))
    return out
