"""A perturbation spec: the distributions a sweep draws each run's faults from.

A sweep's ``--perturb SPEC.toml`` gives *ranges*, not values; every seed draws
its own faults from them (:mod:`cbdsl.sweep.draw`). Each range is written as
``[low, high]`` (uniform) or as one number (fixed)::

    description = "moderate: noise, one knock of the arm, one shove"

    [noise]                      # sensor-noise standard deviations, drawn per run
    base_xy = [0.0, 0.002]       # [m]
    base_theta = [0.0, 0.004]    # [rad]
    joints = [0.0, 0.002]        # [rad]

    [start]                      # start-pose jitter, added to the world's start
    x = [-0.02, 0.02]            # [m]
    y = [-0.02, 0.02]            # [m]
    theta_deg = [-3.0, 3.0]      # [deg]

    [[shove]]                    # a base impulse
    time = [5.0, 20.0]           # [s]
    impulse = [0.0, 4.0]         # magnitude [N·s]
    direction_deg = [0.0, 360.0] # world frame
    probability = 1.0            # the chance this fault happens at all

    [[knock]]                    # an arm joint displaced
    time = [8.0, 20.0]           # [s]
    joints = ["theta2", "theta3"]  # one drawn per run; empty: any arm joint
    delta = [-0.3, 0.3]          # [rad]

    [[object_move]]              # an object picked up and put down elsewhere
    object = "cup"
    time = [35.0, 37.0]          # [s]
    distance = [0.0, 0.05]       # from where it stood then [m], horizontally
    direction_deg = [0.0, 360.0]

    [[saturate]]                 # actuators weakened from ``time`` on
    target = "arm"               # all | arm | base | gripper
    time = [10.0, 30.0]          # [s]
    factor = [0.5, 1.0]

    [success]                    # what else a run needs to count as a success
    object = "cup"               # …this object delivered:
    near = "release"             # not held at the end, within `radius` of this target
    radius = 0.1                 # [m], horizontally
    max_arm_contacts = 0         # at most this many arm contacts (omit: any)
    max_base_contacts = 0

Every value is checked when the file is read, at its key
(:func:`load_perturb_spec`); what only a robot or a world can tell (a joint
name, an object) is checked when a run draws its faults.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Literal, Self

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from cbdsl.errors import DataFileError
from cbdsl.world.limits import MAX_COORDINATE, MAX_IMPULSE, MAX_NOISE, MAX_TIME

__all__ = [
    "Knock",
    "MAX_FAULTS",
    "Noise",
    "ObjectShift",
    "PerturbSpec",
    "PerturbSpecError",
    "SaturateRange",
    "Shove",
    "StartJitter",
    "Success",
    "load_perturb_spec",
    "spec_digest",
]

#: The most faults of each kind one spec may list.
MAX_FAULTS = 100

_FROZEN = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class PerturbSpecError(DataFileError):
    """A perturbation spec that does not validate (reported at its key)."""


def _as_range(value: object) -> object:
    """One number ``v`` is the range ``[v, v]``."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (value, value)
    return value


def _check_range(name: str, value: tuple[float, float]) -> None:
    if value[0] > value[1]:
        raise ValueError(f"{name}: the range's low end {value[0]:g} is above its high end")


# A range type is ``Annotated[tuple[B, B], _AS_RANGE]`` with ``B`` a bounded float (each
# written out, so that type checkers see the aliases as types).
_AS_RANGE = BeforeValidator(_as_range)
_Time = Annotated[float, Field(ge=0.0, le=MAX_TIME)]
_Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
_Impulse = Annotated[float, Field(ge=-MAX_IMPULSE, le=MAX_IMPULSE)]
_Magnitude = Annotated[float, Field(ge=0.0, le=MAX_IMPULSE)]
_Noise = Annotated[float, Field(ge=0.0, le=MAX_NOISE)]
_Degree = Annotated[float, Field(ge=-3600.0, le=3600.0)]
_Distance = Annotated[float, Field(ge=0.0, le=MAX_COORDINATE)]
_Factor = Annotated[float, Field(ge=0.0, le=1.0)]
Times = Annotated[tuple[_Time, _Time], _AS_RANGE]
Coordinates = Annotated[tuple[_Coordinate, _Coordinate], _AS_RANGE]
Impulses = Annotated[tuple[_Impulse, _Impulse], _AS_RANGE]
Magnitudes = Annotated[tuple[_Magnitude, _Magnitude], _AS_RANGE]
Noises = Annotated[tuple[_Noise, _Noise], _AS_RANGE]
Degrees = Annotated[tuple[_Degree, _Degree], _AS_RANGE]
Distances = Annotated[tuple[_Distance, _Distance], _AS_RANGE]
Factors = Annotated[tuple[_Factor, _Factor], _AS_RANGE]
Probability = Annotated[float, Field(ge=0.0, le=1.0)]


class _Ranges(BaseModel):
    """A model whose tuple fields are ranges: each low end must not exceed its high end."""

    model_config = _FROZEN

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        for name in type(self).model_fields:
            value = getattr(self, name)
            if (
                isinstance(value, tuple)
                and len(value) == 2
                and all(isinstance(v, float) for v in value)
            ):
                _check_range(name, value)
        return self


class Noise(_Ranges):
    """Sensor-noise standard deviations, each drawn uniformly per run."""

    base_xy: Noises = (0.0, 0.0)
    """[m]"""
    base_theta: Noises = (0.0, 0.0)
    """[rad]"""
    joints: Noises = (0.0, 0.0)
    """[rad]"""
    gripper: Noises = (0.0, 0.0)
    """[m]"""


class StartJitter(_Ranges):
    """Offsets added to the world's start pose, each drawn uniformly per run."""

    x: Coordinates = (0.0, 0.0)
    """[m]"""
    y: Coordinates = (0.0, 0.0)
    """[m]"""
    theta_deg: Degrees = (0.0, 0.0)
    """The heading's offset [deg]."""


class _Fault(_Ranges):
    time: Times
    """When it strikes [s], drawn uniformly."""
    probability: Probability = 1.0
    """The chance that the fault happens in a run at all."""


class Shove(_Fault):
    """A shove on the base: an impulse of drawn size and direction (world frame)."""

    impulse: Magnitudes
    """Its magnitude [N·s]."""
    direction_deg: Degrees = (0.0, 360.0)
    """Its direction [deg], world frame (0: +x)."""
    angular: Impulses = (0.0, 0.0)
    """A twist about the base's centre [N·m·s]."""


class Knock(_Fault):
    """An arm joint knocked by a drawn angle (clamped to the joint's limits)."""

    joints: Annotated[tuple[str, ...], Field(max_length=64)] = ()
    """The joints one is drawn from (uniformly); empty: every joint of the arm."""
    delta: Impulses
    """The displacement [rad]."""


class ObjectShift(_Fault):
    """An object picked up by someone else and put down a drawn distance away."""

    object: str
    distance: Distances
    """How far from where it started [m], horizontally."""
    direction_deg: Degrees = (0.0, 360.0)
    """Which way [deg], world frame (0: +x)."""


class SaturateRange(_Fault):
    """Actuators weakened from a drawn time on, by a drawn factor (of their nominal limits)."""

    target: Literal["all", "arm", "base", "gripper"]
    factor: Factors


class Success(BaseModel):
    """What a run needs, besides converging, to count as a success."""

    model_config = _FROZEN

    object: str | None = None
    """An object that must be delivered: not held at the end, and near ``near``."""
    near: str | None = None
    """The target (a base, point, line, box or sphere target) it must end near."""
    radius: Annotated[float, Field(gt=0.0, le=MAX_COORDINATE)] = 0.1
    """How near, horizontally [m]."""
    max_arm_contacts: Annotated[int, Field(ge=0)] | None = None
    max_base_contacts: Annotated[int, Field(ge=0)] | None = None

    @model_validator(mode="after")
    def _both(self) -> Success:
        if (self.object is None) != (self.near is None):
            raise ValueError("give both object and near (the object and where it must end)")
        return self


class PerturbSpec(BaseModel):
    """A sweep's perturbations: noise, start jitter and timed faults, as distributions."""

    model_config = _FROZEN

    description: str = ""
    noise: Noise = Noise()
    start: StartJitter = StartJitter()
    shove: Annotated[tuple[Shove, ...], Field(max_length=MAX_FAULTS)] = ()
    knock: Annotated[tuple[Knock, ...], Field(max_length=MAX_FAULTS)] = ()
    object_move: Annotated[tuple[ObjectShift, ...], Field(max_length=MAX_FAULTS)] = ()
    saturate: Annotated[tuple[SaturateRange, ...], Field(max_length=MAX_FAULTS)] = ()
    success: Success = Success()

    @property
    def start_theta_rad(self) -> tuple[float, float]:
        """The heading jitter's range [rad] (written in degrees)."""
        return (math.radians(self.start.theta_deg[0]), math.radians(self.start.theta_deg[1]))


def load_perturb_spec(path: str | Path) -> PerturbSpec:
    """Read and validate a perturbation spec; every problem is reported at its key."""
    from cbdsl.datafile import load_model

    return load_model(path, PerturbSpec, PerturbSpecError, what="perturbation spec")


def spec_digest(spec: PerturbSpec) -> str:
    """A short SHA-256 of the spec's content (what a resumed sweep must match)."""
    text = json.dumps(spec.model_dump(mode="json"), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
