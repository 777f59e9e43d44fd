"""Batch forward kinematics of an arm's link points, for C-space lookup tables.

The arm C-space builder marks obstacle cells by checking every arm link (a capsule
between two frames) at every grid configuration: 1,048,576 of them for the thesis
arm's 32×16×16×16×8 grid. Pinocchio's per-call cost is fine for a controller but
not for that, so :class:`ArmChain` extracts the arm's serial chain once from the
Pinocchio model (each joint's fixed placement after its predecessor, its axis, and
each link point's joint and offset) and a numba kernel evaluates all
configurations in parallel.

Positions are in the arm's base frame (``Resource.base_frame``, the thesis's
manipulator base): they depend on the arm joints only. Multiply by the base frame's
world pose (:meth:`cbdsl.robot.model.RobotModel.frame_pose`) for world coordinates.
The kernel is tested against Pinocchio for every shipped robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

__all__ = ["ArmChain"]


@njit(cache=True, parallel=True)
def _chain_points(Q, R0, t0, axis, prismatic, point_joint, point_offset, out):  # pragma: no cover
    n_cfg, n_joints = Q.shape
    n_points = point_joint.shape[0]
    n_chunks = min(n_cfg, 64)
    for chunk in prange(n_chunks):
        start = chunk * n_cfg // n_chunks
        stop = (chunk + 1) * n_cfg // n_chunks
        R = np.empty((n_joints + 1, 3, 3))
        p = np.empty((n_joints + 1, 3))
        Rp = np.empty((3, 3))
        for s in range(start, stop):
            for a in range(3):
                p[0, a] = 0.0
                for b in range(3):
                    R[0, a, b] = 1.0 if a == b else 0.0
            for k in range(n_joints):
                # fixed placement of joint k after the previous joint's moved frame
                for a in range(3):
                    p[k + 1, a] = p[k, a]
                    for b in range(3):
                        p[k + 1, a] += R[k, a, b] * t0[k, b]
                        acc = 0.0
                        for c in range(3):
                            acc += R[k, a, c] * R0[k, c, b]
                        Rp[a, b] = acc
                x, y, z = axis[k, 0], axis[k, 1], axis[k, 2]
                qk = Q[s, k]
                if prismatic[k]:
                    for a in range(3):
                        p[k + 1, a] += qk * (Rp[a, 0] * x + Rp[a, 1] * y + Rp[a, 2] * z)
                        for b in range(3):
                            R[k + 1, a, b] = Rp[a, b]
                else:
                    c = np.cos(qk)
                    sn = np.sin(qk)
                    v = 1.0 - c
                    M00 = c + x * x * v
                    M01 = x * y * v - z * sn
                    M02 = x * z * v + y * sn
                    M10 = y * x * v + z * sn
                    M11 = c + y * y * v
                    M12 = y * z * v - x * sn
                    M20 = z * x * v - y * sn
                    M21 = z * y * v + x * sn
                    M22 = c + z * z * v
                    for a in range(3):
                        r0, r1, r2 = Rp[a, 0], Rp[a, 1], Rp[a, 2]
                        R[k + 1, a, 0] = r0 * M00 + r1 * M10 + r2 * M20
                        R[k + 1, a, 1] = r0 * M01 + r1 * M11 + r2 * M21
                        R[k + 1, a, 2] = r0 * M02 + r1 * M12 + r2 * M22
            for m in range(n_points):
                j = point_joint[m] + 1
                for a in range(3):
                    acc = p[j, a]
                    for b in range(3):
                        acc += R[j, a, b] * point_offset[m, b]
                    out[s, m, a] = acc


@dataclass(frozen=True, eq=False)
class ArmChain:
    """A serial arm as fixed placements, joint axes and link points (see the module docstring).

    Joint ``k``'s frame is the previous joint's moved frame (the base frame for
    ``k = 0``) times ``(rotation[k], translation[k])``, then the motion about (or
    along, when ``prismatic[k]``) ``axis[k]`` by ``q_k``. Point ``m`` is
    ``offset[m]`` in joint ``point_joint[m]``'s moved frame (``-1``: the base frame).
    """

    joints: tuple[str, ...]
    rotation: np.ndarray  # (n, 3, 3)
    translation: np.ndarray  # (n, 3) [m]
    axis: np.ndarray  # (n, 3), unit
    prismatic: np.ndarray  # (n,) bool
    point_names: tuple[str, ...]
    point_joint: np.ndarray  # (m,) int
    point_offset: np.ndarray  # (m, 3) [m]

    @property
    def n_points(self) -> int:
        return len(self.point_names)

    def points(self, Q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Link point positions [m] in the base frame for each row of ``Q`` (N × n_joints).

        Returns an (N, n_points, 3) array (``out`` if given, which must be float64 and
        C-contiguous of that shape).
        """
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        if Q.ndim == 1:
            Q = Q[None, :]
        if Q.ndim != 2 or Q.shape[1] != len(self.joints):
            raise ValueError(
                f"expected configurations of {len(self.joints)} arm joints, got shape {Q.shape}"
            )
        shape = (Q.shape[0], self.n_points, 3)
        if out is None:
            out = np.empty(shape)
        elif out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 array of shape {shape}")
        if Q.shape[0]:
            _chain_points(
                Q,
                self.rotation,
                self.translation,
                self.axis,
                self.prismatic,
                self.point_joint,
                self.point_offset,
                out,
            )
        return out
