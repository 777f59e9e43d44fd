"""Constrained Jacobians: redirect a controller's output so a frame stays on its manifold.

Thesis 4.1.2 and 4.3.1.2: "fixing the end effector to a certain point in
Cartesian space relates the joint angles of the manipulator to the location of
the mobile platform". In the notation, ``H^<Base>φ(B, hold=ee)``: the base step
``Δx`` is accompanied by the arm motion that keeps frame ``ee`` where its
dominant wants it,

    Δθ = −(P J_θ)⁺ P J_x Δx,

with ``J_x`` and ``J_θ`` the frame's translational Jacobian columns for every
coordinate outside the arm and for the arm, and ``P`` the projector onto the
directions the goal constrains (``I − ddᵀ`` for a line of direction ``d``, ``I``
for a point, ``0`` inside a region). For a point with an approach
(:mod:`cbdsl.cspace.approach`) the hand's approach axis is held too: ``J`` gains
the axis's rows ``∂a/∂q`` and ``P`` an identity block. The pseudo-inverse is damped near
singularities. The wrapped controller's potential, gradient and status are
unchanged: only where its output goes changes.

Both the damped inverse and the compensation are small numba kernels: they run
every tick, on 3 × 5 matrices, where NumPy's per-call overhead would dominate.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from cbdsl.controllers.controller import Controller, Evaluation, Observation
from cbdsl.cspace.approach import approach_residual
from cbdsl.robot.model import RobotModel

__all__ = ["HoldFrame", "damped_pinv"]

#: Projector onto the constrained directions at a frame position (3,) → (3, 3).
Projector = Callable[[np.ndarray], np.ndarray]

_EYE3 = np.eye(3)
_ZERO3 = np.zeros(3)


#: The damping λ of :func:`damped_pinv` (in the units of A's entries, [m/rad] for a Jacobian).
DAMPING = 1e-3


@numba.njit(cache=True, nogil=True)
def _damped_pinv(A, damping):  # pragma: no cover - compiled
    m = A.shape[0]
    eye = np.eye(m)
    return A.T @ np.linalg.solve(A @ A.T + damping**2 * eye, eye)


@numba.njit(cache=True, nogil=True)
def _compensate(J, P, step, arm, other, damping):  # pragma: no cover - compiled
    drift = P @ (np.ascontiguousarray(J[:, other]) @ step[other])
    out = step.copy()
    fix = _damped_pinv(P @ np.ascontiguousarray(J[:, arm]), damping) @ drift
    for c in range(arm.shape[0]):
        out[arm[c]] -= fix[c]
    return out


def damped_pinv(A: np.ndarray, damping: float = DAMPING) -> np.ndarray:
    """``Aᵀ (A Aᵀ + λ² I)⁻¹``: the damped least-squares inverse, finite at singularities."""
    return _damped_pinv(np.ascontiguousarray(A, dtype=np.float64), float(damping))


class HoldFrame(Controller):
    """``inner`` with its output extended by the arm motion that holds ``frame`` (see module)."""

    def __init__(
        self,
        inner: Controller,
        robot: RobotModel,
        frame: str,
        projector: Projector | None,
        label: str | None = None,
        approach_from: str | None = None,
    ) -> None:
        self.inner = inner
        self.robot = robot
        self.frame = frame
        self.projector = projector
        #: the frame the hand's approach axis starts from, when the axis is held too
        self.approach_from = approach_from
        self.label = label or inner.label
        self.seeks_goal = inner.seeks_goal
        self._arm = np.asarray(robot.dofs("Manip"), dtype=np.int64)
        self._other = np.setdiff1d(np.arange(robot.nq), self._arm).astype(np.int64)
        self.outputs = np.union1d(inner.outputs, self._arm)
        robot.frame_id(frame)  # unknown frames fail at binding, not in the first tick

    def compensate(self, q: np.ndarray, step: np.ndarray) -> np.ndarray:
        """``step`` plus the arm motion that keeps the frame on its manifold to first order."""
        fk = self.robot.frame_kinematics(q, self.frame)  # position and Jacobian in one pass
        P = _EYE3 if self.projector is None else self.projector(fk.position)
        J = fk.jacobian[:3]
        if self.approach_from is not None:
            _, Ja = approach_residual(self.robot, q, fk, self.approach_from, _ZERO3, 1.0)
            J = np.vstack([J, Ja])
            P = np.block([[P, np.zeros((3, 3))], [np.zeros((3, 3)), _EYE3]])
        return _compensate(
            np.ascontiguousarray(J),
            np.ascontiguousarray(P, dtype=np.float64),
            np.ascontiguousarray(step, dtype=np.float64),
            self._arm,
            self._other,
            DAMPING,
        )

    def evaluate(self, obs: Observation) -> Evaluation:
        ev = self.inner.evaluate(obs)
        step = self.compensate(obs.q, ev.step)
        cands = ev.candidates
        if cands is not None:
            cands = np.array([self.compensate(obs.q, c) for c in cands])
        # every field of ``ev`` but the step and the candidates (dataclasses.replace is slow)
        return Evaluation(
            potential=ev.potential,
            gradient=ev.gradient,
            step=step,
            status=ev.status,
            reason=ev.reason,
            task_jacobian=ev.task_jacobian,
            holding=ev.holding,
            candidates=cands,
        )

    def potential_at(self, q: np.ndarray) -> float:
        return self.inner.potential_at(q)

    def residual_at(self, q: np.ndarray) -> float | None:
        return self.inner.residual_at(q)

    def activate(self, obs: Observation) -> None:
        self.inner.activate(obs)

    def halt(self) -> None:
        self.inner.halt()
