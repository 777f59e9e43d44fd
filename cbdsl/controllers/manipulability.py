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

import numba
import numpy as np

from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status
from cbdsl.robot.model import RobotModel

__all__ = ["ManipulabilityController"]


@numba.njit(cache=True, nogil=True)
def _ascent(qd, dw, w, low, high, gain, vmax, step, dofs):  # pragma: no cover - compiled
    """Write the capped ascent rate into ``step[dofs]``; return ``‖∇ log w‖`` (feasible part).

    ``_feasible`` of ``∇w/w`` (of ``∇w`` at a singularity), times ``gain``, scaled down
    uniformly if any rate exceeds ``vmax``: :meth:`ManipulabilityController.evaluate`.
    """
    k = qd.shape[0]
    ascent = np.empty(k)
    over = 0.0
    for i in range(k):
        d = dw[i] / w if w > 0 else dw[i]
        if (qd[i] <= low[i] and d < 0) or (qd[i] >= high[i] and d > 0):
            d = 0.0
        ascent[i] = d
        over = max(over, abs(gain * d) / vmax[i])
    for i in range(k):
        rate = gain * ascent[i]
        step[dofs[i]] = rate / over if over > 1.0 else rate
    return np.sqrt(ascent @ ascent)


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

    def evaluate(self, obs: Observation) -> Evaluation:
        q = obs.q
        w, dw = self.robot.manipulability_gradient(q, self.frame, self.dofs)
        gradient = np.zeros(self._n)
        gradient[self.dofs] = -dw
        step = np.zeros(self._n)
        size = _ascent(
            np.ascontiguousarray(q[self.dofs], dtype=np.float64),
            dw,
            float(w),
            self._low,
            self._high,
            float(self.gain),
            self._vmax,
            step,
            self.dofs,
        )
        settled = size < self.tolerance
        return Evaluation(
            potential=-w,
            gradient=gradient,
            step=step,
            status=Status.CONVERGED if settled else Status.RUNNING,
            task_jacobian=gradient[None, :],
        )
