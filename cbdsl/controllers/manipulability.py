"""M: kinematic conditioning by gradient ascent of Yoshikawa's manipulability (thesis 3.2, 4.2.6).

``M^<Manip>φ`` and ``M^<Base,Manip>φ`` bind the arm, or the arm and the base's
planar degrees of freedom, as the columns of the end effector's translational
Jacobian J (3 × n). The potential is ``Φ = −w`` with ``w = √det(J Jᵀ)``, so
lower is better as for every controller; the gradient is Pinocchio-backed and
analytic (:meth:`cbdsl.robot.model.RobotModel.manipulability_gradient`).

The step ascends ``log w``: ``u = k ∇w / w`` [rad/s], which is scale-free (w's
units depend on the arm's size) and capped at the joints' velocity limits. Joint
limits are respected: at a limit, gradient components pushing past it are
dropped. M seeks no goal; it converges when ``‖∇ log w‖`` over the directions it
may move falls below its tolerance, or at its constrained equilibrium in a
composition.
"""

from __future__ import annotations

import math

import numpy as np

from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status
from cbdsl.robot.model import RobotModel

__all__ = ["ManipulabilityController"]


class ManipulabilityController(Controller):
    """Gradient ascent of w over the bound resources' coordinates."""

    seeks_goal = False

    def __init__(
        self,
        robot: RobotModel,
        resources: tuple[str, ...],
        label: str,
        frame: str = "ee",
        gain: float = 0.5,
        tolerance: float = 0.05,
        limit_margin: float = 1e-3,
    ) -> None:
        """``gain`` [rad/s per unit of ‖∇ log w‖]; ``tolerance`` on ‖∇ log w‖ [1/rad]."""
        self.robot = robot
        self.label = label
        self.frame = frame
        self.dofs = robot.dofs(resources)
        self.outputs = self.dofs
        self.gain = gain
        self.tolerance = tolerance
        self.margin = limit_margin
        self._n = robot.nq
        self._vmax = robot.velocity[self.dofs]
        #: a coordinate at or past these may not move further out [its units]
        self._low = robot.lower[self.dofs] + limit_margin
        self._high = robot.upper[self.dofs] - limit_margin

    def potential_at(self, q: np.ndarray) -> float:
        return -self.robot.manipulability(q, self.frame, self.dofs)

    def _feasible(self, q: np.ndarray, direction: np.ndarray) -> np.ndarray:
        qd = q[self.dofs]
        blocked = ((qd <= self._low) & (direction < 0)) | ((qd >= self._high) & (direction > 0))
        return np.where(blocked, 0.0, direction)

    def evaluate(self, obs: Observation) -> Evaluation:
        q = obs.q
        w, dw = self.robot.manipulability_gradient(q, self.frame, self.dofs)
        gradient = np.zeros(self._n)
        gradient[self.dofs] = -dw
        ascent = self._feasible(q, dw / w) if w > 0 else self._feasible(q, dw)
        rate = self.gain * ascent
        over = float((np.abs(rate) / self._vmax).max(initial=0.0))
        if over > 1.0:
            rate = rate / over
        step = np.zeros(self._n)
        step[self.dofs] = rate
        settled = math.sqrt(float(ascent @ ascent)) < self.tolerance  # ‖ascent‖
        return Evaluation(
            potential=-w,
            gradient=gradient,
            step=step,
            status=Status.CONVERGED if settled else Status.RUNNING,
            task_jacobian=gradient[None, :],
        )
