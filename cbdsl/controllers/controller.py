"""The one interface every controller implements, so composition treats them alike.

A bound controller φ^σ_τ (thesis 4.1.2) has a potential Φ over its inputs σ,
maps its gradient into the actuators τ through Jacobians, proposes a step, and
reports a status. Everything is expressed over the robot's full *control
coordinates* ``q`` (base pose, arm joints, gripper; see docs/architecture.md),
because a dominant's potential can depend on coordinates outside its own τ —
the arm's Cartesian goal moves when the base moves — and "subject to" must see
that.

Lower potential is better for every controller (the manipulability controller
uses Φ = −w). Steps are velocities in control coordinates per second
([m/s], [rad/s]).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

__all__ = ["Controller", "Evaluation", "Observation", "Status"]


class Status(StrEnum):
    RUNNING = "running"
    CONVERGED = "converged"
    FAILED = "failed"


@dataclass(frozen=True, slots=True)
class Observation:
    """What the controllers see in one tick: the measured configuration and the gripper's sensing.

    ``q`` is in control coordinates; ``time`` [s]; ``holding`` names the object
    between the fingers (contact sensing), ``closed_on_nothing`` says the gripper
    closed fully on nothing; ``objects`` maps each object's name to its sensed
    centre ``(x, y, z)`` [m, world frame] (what a target that ``follows`` it reads);
    ``qd`` the measured rates of the control coordinates (the base's world-frame
    ``(ẋ, ẏ, θ̇)`` by odometry, then the joints), or ``None`` where nothing measures them.
    """

    q: np.ndarray
    time: float = 0.0
    holding: str | None = None
    closed_on_nothing: bool = False
    objects: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    qd: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class Evaluation:
    """What a controller says about the current configuration, for one tick.

    - ``potential``: Φ(q), lower is better.
    - ``gradient``: ∇_q Φ over all control coordinates (zeros where Φ does not depend).
    - ``step``: the preferred velocity over all control coordinates, non-zero only
      on the controller's outputs τ (and on the coordinates a constrained Jacobian
      adds, see :mod:`cbdsl.composition`).
    - ``task_jacobian``: the Jacobian of the controller's task (k × n): what a strict
      null-space subordinate must leave unchanged.
    - ``holding``: whether the controller sits at its goal and holds it there; a
      dominant that holds constrains its subordinates to its task's null space,
      because at a minimum its gradient vanishes and a first-order test would let
      a subordinate drift (the trap of docs/semantics.md).
    """

    potential: float
    gradient: np.ndarray
    step: np.ndarray
    status: Status = Status.RUNNING
    reason: str | None = None
    task_jacobian: np.ndarray | None = None
    holding: bool = False
    candidates: np.ndarray | None = field(default=None, repr=False)
    #: judge this controller by its exact residual (``residual_at``), not its potential,
    #: when it is a dominant: it holds its goal, or is close enough to it that its
    #: potential (a coarse field) cannot see what a subordinate does to it
    residual_figure: bool = False


class Controller(ABC):
    """Base of every controller type (H, M, G and any registered later).

    Subclasses set ``label`` (for logs, e.g. ``H^<Base>φ(B)``) and ``outputs``
    (the indices of the control coordinates they actuate) and implement
    :meth:`evaluate` and :meth:`potential_at`. :meth:`activate` and :meth:`halt`
    bracket each period in which the controller is part of the active step.
    """

    label: str
    outputs: np.ndarray
    #: Whether the controller has a goal to reach (H with a goal, G) or only an
    #: objective to improve (M, H without a goal). A goal seeker converges only at
    #: its goal; the others converge at their constrained equilibrium.
    seeks_goal: bool = True

    @abstractmethod
    def evaluate(self, obs: Observation) -> Evaluation:
        """Potential, gradient, step and status for what is observed now."""

    @abstractmethod
    def potential_at(self, q: np.ndarray) -> float:
        """Φ at another configuration (exact; used by search-mode subject-to)."""

    def residual_at(self, q: np.ndarray) -> float | None:
        """The size of the task residual at ``q`` while holding ([m], [rad]); ``None``: none.

        The run-time monitor of ``◁`` (:mod:`cbdsl.composition.monitor`) compares a
        holding dominant's residual, not its potential, which is flat at its minimum.
        """
        return None

    def candidates(self, q: np.ndarray, evaluation: Evaluation) -> np.ndarray:
        """Candidate steps ranked best first (search mode); by default the step alone."""
        if evaluation.candidates is not None:
            return evaluation.candidates
        return evaluation.step[None, :]

    def activate(self, obs: Observation) -> None:  # noqa: B027 - optional hook
        """Called when the step holding this controller becomes active."""

    def halt(self) -> None:  # noqa: B027 - optional hook
        """Called when the step holding this controller stops being active."""
