"""A policy bound to a robot and a world: what the scheduler runs.

Binding (``cbdsl.binding.binder``) turns a checked policy AST, a robot model and
a world into a :class:`BoundPolicy`: one composition tree of controller
instances per sequence step, the links between steps, the run options, and how
control coordinates map onto the backend's actuators. The scheduler needs
nothing else, so it never sees the AST, Pinocchio or world files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cbdsl.composition.sequence import Link
from cbdsl.composition.tree import (
    BaseAcceleration,
    Mode,
    Node,
    NoSideslip,
    PositionLimits,
    leaves,
)
from cbdsl.controllers.controller import Controller
from cbdsl.errors import Diagnostic
from cbdsl.source import Span

__all__ = ["Actuation", "BoundPolicy", "BoundStep"]


@dataclass(frozen=True)
class BoundStep:
    """One element of the top-level sequence: a ◁/; tree, its text and where it was written.

    ``timeout`` [s] bounds each activation (the step's own ``@ {timeout = …}``,
    else ``option timeout``); ``retries`` is the step's own bound on how often
    the ⇌ into it goes back (``None``: the policy's ``retries``).
    """

    tree: Node
    label: str
    span: Span | None = None
    timeout: float | None = None
    retries: int | None = None

    @property
    def controllers(self) -> list[Controller]:
        return leaves(self.tree)


@dataclass(frozen=True)
class Actuation:
    """Where base, arm and gripper sit in the control coordinates, and their velocity limits.

    ``velocity_limits`` [units/s] bounds each coordinate's rate;
    ``base_speed`` [m/s] bounds the norm of the base's planar velocity.
    """

    coordinates: tuple[str, ...]
    base: slice | None
    arm: slice | None
    gripper: int | None
    velocity_limits: np.ndarray
    base_speed: float | None = None
    #: a differential base's no-sideways-motion constraint, and its look-ahead [m]
    sideslip: NoSideslip | None = None
    lookahead: float = 0.0
    #: how much the base's drive can change its velocity in a tick (None without a base)
    acceleration: BaseAcceleration | None = None

    def base_command(self, q: np.ndarray, u: np.ndarray) -> tuple[float, float, float] | None:
        """The backend's base command for the base motion ``u[base]`` at ``q``.

        A differential base is commanded by the velocity of its look-ahead point,
        ``(ẋ − d θ̇ sin θ, ẏ + d θ̇ cos θ)``, which its tracking law turns back into
        exactly this motion; a holonomic base takes ``(ẋ, ẏ, θ̇)`` as it is.
        """
        if self.base is None:
            return None
        vx, vy, w = (float(v) for v in u[self.base])
        if self.sideslip is None:
            return (vx, vy, w)
        th = float(q[self.sideslip.theta])
        d = self.lookahead
        return (vx - d * w * np.sin(th), vy + d * w * np.cos(th), w)

    def saturation(self, command: np.ndarray) -> float:
        """The largest factor in ``(0, 1]`` that brings ``command`` within every limit.

        One factor for the whole command: scaling by a positive number keeps the
        sign of every ``∇Φ·u``, so the subject-to guarantees survive saturation.
        """
        size = np.abs(command)
        moving = size > 0
        ratios = self.velocity_limits[moving] / size[moving]
        scale = float(min(1.0, ratios.min(initial=np.inf)))
        if self.base is not None and self.base_speed is not None:
            planar = command[self.base]
            speed = float(np.hypot(planar[0], planar[1]))
            if speed > 0:
                scale = min(scale, self.base_speed / speed)
        return scale


@dataclass(frozen=True)
class BoundPolicy:
    """Everything a run needs: steps, links, options, actuation, and the frame to record.

    ``links[i]`` joins step ``i`` to step ``i − 1`` (``links[0]`` is ``→``).
    ``limits`` are the robot's position limits, the most dominant constraint.
    ``ee_position`` maps a configuration to the end effector's world position
    [m], for the run log; ``None`` when the robot has no arm.
    """

    steps: tuple[BoundStep, ...]
    links: tuple[Link, ...]
    mode: Mode
    retries: int
    actuation: Actuation
    robot: str
    world: str
    ee_position: Callable[[np.ndarray], np.ndarray] | None = None
    limits: PositionLimits | None = None
    #: the RobotModel and World bound to (what a backend for this policy is built from)
    robot_model: Any = None
    world_model: Any = None
    #: binding's notes and warnings, located (e.g. a base goal the composition cannot keep)
    notes: tuple[Diagnostic, ...] = ()
