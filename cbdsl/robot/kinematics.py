"""Forward kinematics, Jacobians and Yoshikawa's manipulability, in control coordinates.

:class:`Kinematics` wraps one Pinocchio model and one reused ``Data``: a frame's
world pose, its world-aligned 6×n Jacobian (linear rows first, then angular, as
Pinocchio's ``LOCAL_WORLD_ALIGNED``) over any subset of the control coordinates,
and the manipulability with its gradient.

**Manipulability** (thesis section 3.2.1) is w = √det(J Jᵀ) for the translational
(3×n) Jacobian J of a frame over the bound coordinates; with fewer coordinates than
rows it is √det(Jᵀ J), the product of J's singular values either way.

**Its gradient is analytic.** In world-aligned coordinates every control
coordinate is a revolute or prismatic joint of one serial chain to the frame (the
base's x and y are prismatic along the world axes, θ revolute about the world z).
With ``Jv`` and ``Jω`` the linear and angular columns, the derivative of the
linear column ``i`` with respect to coordinate ``k`` is

    ∂Jv_i/∂q_k = Jω_k × Jv_i   when k is i or one of its ancestors,
    ∂Jv_i/∂q_k = Jω_i × Jv_k   otherwise,

(for revolute axes z this is the familiar z_k × J_i and z_i × J_k; prismatic columns
have Jω = 0). With the singular value decomposition J = U Σ Vᵀ, w = Π σ_j and
∂w/∂q_k = Σ_i (Π_{j≠i} σ_j) u_iᵀ (∂J/∂q_k) v_i, which equals w·tr(J⁺ ∂J/∂q_k) where J
has full rank and stays finite at singularities. Both kernels are numba-compiled; a
warm evaluation takes a few microseconds (``cbdsl bench --only robot``).

**One Pinocchio pass per configuration and frame.** Within a scheduler tick several
controllers ask for the same frame at the same ``q`` (the arm's goal residual, the
manipulability gradient, a held frame's compensation). :class:`Kinematics` keeps the
last configuration's Pinocchio Jacobian and placement of each frame asked for
(read-only copies) and serves repeated requests at the same ``q`` from them; a new
``q`` starts afresh. The cache is exact: it is keyed on ``q``'s bytes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit

from cbdsl.robot.coordinates import ColumnSelection, CoordinateMap

__all__ = [
    "FrameKinematics",
    "Kinematics",
    "manipulability",
    "manipulability_gradient",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@njit(cache=True)
def _manipulability(Jv):  # pragma: no cover - compiled
    m, n = Jv.shape
    if m == 3 and n >= 3:  # the usual case: det of the 3×3 J Jᵀ, written out
        a = np.zeros((3, 3))
        for r in range(3):
            for c in range(r, 3):
                acc = 0.0
                for k in range(n):
                    acc += Jv[r, k] * Jv[c, k]
                a[r, c] = acc
                a[c, r] = acc
        d = (
            a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1])
            - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
            + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0])
        )
    else:
        A = Jv @ Jv.T if n >= m else Jv.T @ Jv
        d = np.linalg.det(A)
    return np.sqrt(d) if d > 0.0 else 0.0


@njit(cache=True)
def _manipulability_gradient(Jv, Jw, before):  # pragma: no cover - compiled
    n = Jv.shape[1]
    U, s, Vt = np.linalg.svd(Jv, full_matrices=False)
    r = s.shape[0]
    w = 1.0
    for i in range(r):
        w *= s[i]
    coef = np.ones(r)
    for i in range(r):
        for j in range(r):
            if j != i:
                coef[i] *= s[j]
    G = np.zeros((3, n))  # Σ_i coef_i u_i v_iᵀ
    for i in range(r):
        for a in range(3):
            ua = U[a, i] * coef[i]
            for c in range(n):
                G[a, c] += ua * Vt[i, c]
    grad = np.zeros(n)
    for k in range(n):
        acc = 0.0
        for i in range(n):
            if before[k, i]:
                ax, ay, az = Jw[0, k], Jw[1, k], Jw[2, k]
                bx, by, bz = Jv[0, i], Jv[1, i], Jv[2, i]
            else:
                ax, ay, az = Jw[0, i], Jw[1, i], Jw[2, i]
                bx, by, bz = Jv[0, k], Jv[1, k], Jv[2, k]
            acc += (ay * bz - az * by) * G[0, i]
            acc += (az * bx - ax * bz) * G[1, i]
            acc += (ax * by - ay * bx) * G[2, i]
        grad[k] = acc
    return w, grad


def manipulability(Jv: np.ndarray) -> float:
    """w = √det(J Jᵀ) of a translational Jacobian (√det(Jᵀ J) with fewer columns than rows)."""
    return float(_manipulability(np.ascontiguousarray(Jv, dtype=np.float64)))


def manipulability_gradient(J: np.ndarray, before: np.ndarray) -> tuple[float, np.ndarray]:
    """(w, ∂w/∂q) from a 6×n world-aligned Jacobian of a serial chain.

    ``before[k, i]`` says whether coordinate ``k`` is coordinate ``i`` or one of its
    ancestors along the chain (see the module docstring).
    """
    J = np.asarray(J, dtype=np.float64)
    Jv = np.ascontiguousarray(J[:3])
    Jw = np.ascontiguousarray(J[3:])
    w, grad = _manipulability_gradient(Jv, Jw, np.ascontiguousarray(before, dtype=np.bool_))
    return float(w), grad


class FrameKinematics(NamedTuple):
    """One frame at one configuration: world position [m], rotation, 6×n Jacobian.

    ``dofs`` are the control coordinates the Jacobian's columns belong to.
    """

    position: np.ndarray
    rotation: np.ndarray
    jacobian: np.ndarray
    dofs: np.ndarray


class Kinematics:
    """Kinematics of one Pinocchio model in control coordinates (one reused ``Data``).

    Not thread-safe: use one instance per thread. ``coords`` is a
    :class:`~cbdsl.robot.coordinates.CoordinateMap`; ``before`` is the n×n ancestry
    relation over control coordinates used by the gradient. ``q`` arguments must be
    float64 vectors of the n control coordinates (:class:`~cbdsl.robot.model.RobotModel`
    checks them); ``dofs`` arguments are integer index arrays into them.
    """

    def __init__(self, model: pin.Model, coords: CoordinateMap, before: np.ndarray) -> None:
        self.model = model
        self.data = model.createData()
        self.coords = coords
        self.before = np.ascontiguousarray(before, dtype=np.bool_)
        self._moves_with_base = [coords.has_base and f.parentJoint != 0 for f in model.frames]
        self._selections: dict[bytes, tuple[ColumnSelection, np.ndarray]] = {}
        #: the configuration (bytes) the entries of ``_passes`` were computed at
        self._q_key: bytes | None = None
        #: frame id → (Pinocchio's 6×nv world-aligned Jacobian, 4×4 placement), read-only
        self._passes: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _selection(self, dofs: np.ndarray) -> tuple[ColumnSelection, np.ndarray]:
        key = dofs.tobytes()
        hit = self._selections.get(key)
        if hit is None:
            before = np.ascontiguousarray(self.before[np.ix_(dofs, dofs)])
            hit = (self.coords.select(dofs), before)
            self._selections[key] = hit
        return hit

    def _pass(self, q: np.ndarray, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio's Jacobian and the placement of a frame at ``q``, once per configuration."""
        key = q.tobytes()
        if key != self._q_key:
            self._q_key = key
            self._passes.clear()
        hit = self._passes.get(frame_id)
        if hit is None:
            q_pin = self.coords.to_pinocchio_unchecked(q)
            J_pin = pin.computeFrameJacobian(self.model, self.data, q_pin, frame_id, _LWA)
            H = self.data.oMf[frame_id].homogeneous
            J_pin.setflags(write=False)
            H.setflags(write=False)
            hit = (J_pin, H)
            self._passes[frame_id] = hit
        return hit

    def _jacobian(self, q: np.ndarray, frame_id: int, sel: ColumnSelection) -> np.ndarray:
        J_pin = self._pass(q, frame_id)[0]
        return CoordinateMap.columns(J_pin, sel, self._moves_with_base[frame_id])

    def pose(self, q: np.ndarray, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
        """World position [m] and rotation matrix of a frame."""
        q_pin = self.coords.to_pinocchio_unchecked(q)
        pin.forwardKinematics(self.model, self.data, q_pin)
        H = pin.updateFramePlacement(self.model, self.data, frame_id).homogeneous
        return H[:3, 3], H[:3, :3]

    def frame_kinematics(self, q: np.ndarray, frame_id: int, dofs: np.ndarray) -> FrameKinematics:
        """Position, rotation and 6×len(dofs) Jacobian of a frame, in one pass."""
        sel, _ = self._selection(dofs)
        J_pin, H = self._pass(q, frame_id)
        J = CoordinateMap.columns(J_pin, sel, self._moves_with_base[frame_id])
        return FrameKinematics(position=H[:3, 3], rotation=H[:3, :3], jacobian=J, dofs=sel.dofs)

    def jacobian(self, q: np.ndarray, frame_id: int, dofs: np.ndarray) -> np.ndarray:
        """The frame's 6×len(dofs) world-aligned Jacobian (linear rows, then angular)."""
        return self._jacobian(q, frame_id, self._selection(dofs)[0])

    def manipulability(self, q: np.ndarray, frame_id: int, dofs: np.ndarray) -> float:
        """w of the frame's translational Jacobian over ``dofs``."""
        J = self._jacobian(q, frame_id, self._selection(dofs)[0])
        return float(_manipulability(J[:3]))

    def manipulability_gradient(
        self, q: np.ndarray, frame_id: int, dofs: np.ndarray
    ) -> tuple[float, np.ndarray]:
        """(w, ∂w/∂q[dofs]) for the frame's translational Jacobian over ``dofs``."""
        sel, before = self._selection(dofs)
        J = self._jacobian(q, frame_id, sel)
        w, grad = _manipulability_gradient(J[:3], J[3:], before)
        return float(w), grad
