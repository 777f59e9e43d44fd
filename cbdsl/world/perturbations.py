"""Faults and sensor noise for a run: what a world file's ``[perturbations]`` holds.

A world can carry the perturbations of its scenario, so that a disturbed run is
reproduced from files alone (the thesis moves the object during Experiment 2)::

    [perturbations.noise]          # Gaussian sensor noise (standard deviations)
    base_xy = 0.005                # [m]
    joints = 0.002                 # [rad]

    [[perturbations.events]]       # timed faults, in any order
    kind = "object_move"           # base_impulse | joint_displacement | object_move | saturation
    time = 40.0                    # [s]
    object = "cup"
    position = [3.1, 7.4]

``cbdsl run``'s fault options add to these (its ``--noise`` replaces the
world's). The simulator's port (:mod:`cbdsl.sim.spec`) takes the same models.
Every value is checked when the model is built; names the world cannot know
(an arm joint) are checked when the run's robot is bound.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from cbdsl.world.limits import MAX_EVENTS, Coordinate, Impulse, Noise, Time

__all__ = [
    "BaseImpulse",
    "JointDisplacement",
    "ObjectMove",
    "Perturbation",
    "PerturbationSpec",
    "Saturation",
    "SensorNoise",
]

_FROZEN = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class SensorNoise(BaseModel):
    """Gaussian noise on the measured ``q`` (zero-mean, standard deviations); the truth is kept."""

    model_config = _FROZEN

    base_xy: Noise = 0.0
    """On the base's x and y [m]."""
    base_theta: Noise = 0.0
    """On the base's heading [rad]."""
    joints: Noise = 0.0
    """On every arm joint [rad] (the Edubot's servos gave no feedback: 0)."""
    gripper: Noise = 0.0
    """On the gripper opening [m]."""


class _Timed(BaseModel):
    model_config = _FROZEN

    time: Time
    """When the fault strikes [s]; it applies at the first physics step at or after it."""


class BaseImpulse(_Timed):
    """A shove on the base: a world-frame impulse through its centre and a twist."""

    kind: Literal["base_impulse"] = "base_impulse"
    impulse: tuple[Impulse, Impulse]
    """(Jx, Jy) [N·s], world frame."""
    angular_impulse: Impulse = 0.0
    """[N·m·s], counter-clockwise positive."""


class JointDisplacement(_Timed):
    """An arm joint knocked by ``delta`` [rad] (clamped to its limits)."""

    kind: Literal["joint_displacement"] = "joint_displacement"
    joint: str
    delta: Impulse
    """[rad]"""


class ObjectMove(_Timed):
    """An object picked up by someone else and put at ``position`` (released if it was held)."""

    kind: Literal["object_move"] = "object_move"
    object: str
    position: tuple[Coordinate, Coordinate] | tuple[Coordinate, Coordinate, Coordinate]
    """New centre (x, y) [m] (resting on what is beneath) or (x, y, z) [m]."""


class Saturation(_Timed):
    """Actuators weakened: from ``time`` on, the target's speed limits are × ``factor``.

    Not cumulative: each saturation sets the factor relative to the nominal limits
    (``factor = 1`` restores them, ``0`` stalls the actuator).
    """

    kind: Literal["saturation"] = "saturation"
    target: Literal["all", "arm", "base", "gripper"]
    factor: float = Field(ge=0, le=1)


#: One timed fault, told apart by ``kind``.
Perturbation = Annotated[
    BaseImpulse | JointDisplacement | ObjectMove | Saturation, Field(discriminator="kind")
]


class PerturbationSpec(BaseModel):
    """Sensor noise for the whole run and the timed faults, all drawn from the run's seed."""

    model_config = _FROZEN

    noise: SensorNoise = SensorNoise()
    events: Annotated[tuple[Perturbation, ...], Field(max_length=MAX_EVENTS)] = ()

    def describe(self) -> list[str]:
        """One line for the noise (if any) and one per event, in time order."""
        noise = [
            f"{name} {value:g} {unit}"
            for name, value, unit in (
                ("base_xy", self.noise.base_xy, "m"),
                ("base_theta", self.noise.base_theta, "rad"),
                ("joints", self.noise.joints, "rad"),
                ("gripper", self.noise.gripper, "m"),
            )
            if value
        ]
        lines = [f"sensor noise (std): {', '.join(noise)}"] if noise else []
        for e in sorted(self.events, key=lambda e: e.time):
            fields = e.model_dump(exclude={"time", "kind"})
            detail = ", ".join(f"{k} {v}" for k, v in fields.items())
            lines.append(f"at {e.time:g} s: {e.kind} ({detail})")
        return lines
