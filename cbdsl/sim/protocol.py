"""The contract between the scheduler and a simulator backend.

The scheduler drives a :class:`Backend` at a fixed control rate::

    state = backend.reset(seed)
    while running:
        backend.apply(command_for(state))     # held until the next apply
        state = backend.advance(period)       # physics steps of backend.dt inside
        log(state, backend.events())          # events are drained

**Coordinates.** ``State.q`` is in the project's *control coordinates*: the
base pose ``(x [m], y [m], θ [rad])`` when there is a base, then the arm joints
[rad], then the gripper opening [m]; :attr:`Backend.layout` names the entries.
θ is wrapped to [−π, π). ``q`` is what the robot *measures* (with the configured
sensor noise, drawn once per :meth:`Backend.advance`); ``q_true`` is the truth.

**Commands.** :class:`Command` carries the base's world-frame planar velocity
(as the harmonic base controller produces it), the arm's joint rates and the
gripper's target opening. ``None`` leaves a resource idle: the base and arm
come to rest, the gripper holds its last target. Backends clip everything to
the robot's limits; malformed commands (wrong length, NaN) raise
:class:`CommandError`.

:class:`State`, :class:`Command` and :class:`SimEvent` are frozen dataclasses
rather than pydantic models: they are built every control tick, and their
arrays are read-only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol, runtime_checkable

import numpy as np

from cbdsl.errors import CbdslError
from cbdsl.sim.spec import QLayout, SimSpec

__all__ = [
    "Backend",
    "Command",
    "CommandError",
    "EventKind",
    "ObjectPose",
    "SimEvent",
    "State",
]


class CommandError(CbdslError):
    """A command a backend cannot execute: wrong number of rates, NaN, a missing resource."""


@dataclass(frozen=True, slots=True)
class Command:
    """What every actuator should do until the next command.

    ``base_velocity`` is ``(vx [m/s], vy [m/s], ω [rad/s])`` in the world frame;
    a differential base tracks ``(vx, vy)`` with its look-ahead law and ignores ω.
    ``arm_velocity`` holds one rate per arm joint [rad/s]. ``gripper`` is the
    target finger opening [m]. ``None`` means idle (see the module docstring).
    """

    base_velocity: Sequence[float] | None = None
    arm_velocity: Sequence[float] | np.ndarray | None = None
    gripper: float | None = None
    base_twist: Sequence[float] | None = None
    """A differential base's own ``(v [m/s], ω [rad/s])`` (forward speed, turn rate),
    instead of ``base_velocity``: no tracking law, the wheels' limits still apply."""


class EventKind(StrEnum):
    """What happened; :attr:`SimEvent.subject` says to what."""

    CONTACT_BEGIN = "contact_begin"
    """The base touched an obstacle (subject) or the world's walls (``bounds``)."""
    CONTACT_END = "contact_end"
    ARM_COLLISION_BEGIN = "arm_collision_begin"
    """An arm link (detail) entered an obstacle (subject), by its own motion or the base's."""
    ARM_COLLISION_END = "arm_collision_end"
    GRASP = "grasp"
    """The gripper closed on an object (subject)."""
    RELEASE = "release"
    """The gripper let an object (subject) go; detail says why."""
    CLOSED_ON_NOTHING = "closed_on_nothing"
    """The gripper closed fully with nothing between its fingers."""
    PERTURBATION = "perturbation"
    """A fault struck; subject is its kind, detail its parameters."""


@dataclass(frozen=True, slots=True)
class SimEvent:
    """Something that happened at ``time`` [s] (the end of the physics step it happened in)."""

    time: float
    kind: EventKind
    subject: str
    detail: str = ""


@dataclass(frozen=True, slots=True)
class ObjectPose:
    """An object's centre [m] in the world, and whether the gripper holds it."""

    name: str
    position: tuple[float, float, float]
    held: bool


@dataclass(frozen=True, slots=True)
class State:
    """A snapshot of the simulation at ``time`` [s]; arrays are read-only."""

    time: float
    q: np.ndarray
    """Measured configuration (control coordinates, with sensor noise)."""
    q_true: np.ndarray
    """True configuration."""
    qd: np.ndarray
    """True rates: base (vx [m/s], vy [m/s], ω [rad/s]) world frame, joints, gripper [m/s]."""
    gripper_opening: float | None
    """True finger opening [m] (``None`` without a gripper)."""
    holding: str | None
    """Name of the object in the gripper."""
    closed_on_nothing: bool
    """The gripper closed fully on nothing (cleared when it opens)."""
    base_contacts: int
    """Contacts the base has begun since reset."""
    arm_collisions: int
    """(link, obstacle) collisions the arm has begun since reset."""
    touching: tuple[str, ...]
    """Obstacles (and ``bounds``) the base touches now."""
    arm_colliding: tuple[str, ...]
    """Obstacles some arm link is inside now."""
    objects: tuple[ObjectPose, ...]

    def object(self, name: str) -> ObjectPose:
        """The pose of object ``name``."""
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)


@runtime_checkable
class Backend(Protocol):
    """A simulator the scheduler can drive; see the module docstring for the loop."""

    @property
    def spec(self) -> SimSpec:
        """What is simulated."""
        ...

    @property
    def dt(self) -> float:
        """The physics step [s]; :meth:`advance` runs whole steps of it."""
        ...

    @property
    def layout(self) -> QLayout:
        """Where base, arm and gripper sit in ``State.q``."""
        ...

    def reset(self, seed: int | None = None) -> State:
        """Start over from the spec's start state; ``seed`` (default: the spec's) seeds noise."""
        ...

    def state(self) -> State:
        """The state after the last reset or advance (no time passes)."""
        ...

    def apply(self, command: Command) -> None:
        """Hold ``command`` from now until the next apply."""
        ...

    def advance(self, duration: float) -> State:
        """Simulate ``duration`` [s] (in whole physics steps overall); return the new state."""
        ...

    def events(self) -> list[SimEvent]:
        """The events since the last call, oldest first (the list is drained)."""
        ...
