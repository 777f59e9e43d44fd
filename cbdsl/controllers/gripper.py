"""G: the gripper (contact) controller, opening or closing to a target width (thesis 3.3).

``G^<Gripper>φ(open)`` opens to the gripper's full width; ``G^<Gripper>φ(close)``
closes, and expects to grasp: it converges on contact with an object between the
fingers, and *fails* ("closed on nothing") when the fingers close fully on
nothing, so that a ``⇌`` retry has something to react to. ``width=W`` [m] sets
another target; ``expect=none`` closes without expecting an object.

The potential is the opening's distance to the target [m] (0 while holding an
object when closing). The step is the rate toward the target, limited by the
gripper's speed; the scheduler turns it into a target opening one period ahead.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status
from cbdsl.robot.model import RobotModel

__all__ = ["GripperController"]

#: Opening error below which the gripper has reached its target [m].
REACHED = 1e-3


class GripperController(Controller):
    """Open or close the gripper to a width; succeed on contact, fail on an empty close."""

    def __init__(
        self,
        robot: RobotModel,
        action: Literal["open", "close"],
        label: str,
        width: float | None = None,
        expect_grasp: bool | None = None,
        time_constant: float = 0.1,
        inset: float = 0.0,
    ) -> None:
        """``time_constant`` [s]: the rate is the error over this, up to the speed limit.

        ``inset`` [m]: open and close aim this far inside the opening's limits (the
        composition keeps every coordinate that far inside them).
        """
        g = robot.gripper
        if g is None:
            raise ValueError(f"robot {robot.name} has no gripper")
        self.label = label
        self.index = int(g.indices[0])
        self.outputs = np.array([self.index])
        lo, hi = float(g.lower[0]), float(g.upper[0])
        self.action = action
        if width is None:
            width = hi - inset if action == "open" else lo + inset
        self.target = float(width)
        self.expect_grasp = (action == "close") if expect_grasp is None else expect_grasp
        self.speed = float(g.velocity[0])
        self.tau = time_constant
        self._n = robot.nq
        jac = np.zeros((1, self._n))
        jac[0, self.index] = 1.0
        self._jacobian = jac

    def potential_at(self, q: np.ndarray) -> float:
        return abs(float(q[self.index]) - self.target)

    def evaluate(self, obs: Observation) -> Evaluation:
        opening = float(obs.q[self.index])
        error = opening - self.target
        gradient = np.zeros(self._n)
        gradient[self.index] = np.sign(error)
        step = np.zeros(self._n)
        step[self.index] = float(np.clip(-error / self.tau, -self.speed, self.speed))
        closing = self.action == "close"
        if closing and obs.holding is not None:
            return Evaluation(
                0.0,
                np.zeros(self._n),
                np.zeros(self._n),
                Status.CONVERGED,
                task_jacobian=self._jacobian,
                holding=True,
            )
        reached = abs(error) < REACHED
        if closing and self.expect_grasp and (obs.closed_on_nothing or reached):
            return Evaluation(
                abs(error),
                gradient,
                np.zeros(self._n),
                Status.FAILED,
                "closed on nothing",
                task_jacobian=self._jacobian,
            )
        if reached:
            return Evaluation(
                abs(error),
                gradient,
                np.zeros(self._n),
                Status.CONVERGED,
                task_jacobian=self._jacobian,
                holding=True,
            )
        return Evaluation(abs(error), gradient, step, Status.RUNNING, task_jacobian=self._jacobian)
