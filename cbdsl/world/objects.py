"""Graspable objects: what the gripper picks up and carries.

An object is a box (``size = [x, y, z]`` [m]) or an upright cylinder (``radius``
and ``height`` [m]) of some ``mass`` [kg], standing with the centre of its bottom
face at ``at = [x, y, z]`` [m, world frame] and turned by ``yaw_deg`` about the
vertical. Objects are not obstacles: the simulator gives them bodies, and the
grasp and release targets say where the end effector should meet them.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, model_validator

from cbdsl.world.limits import Angle, Coordinate, Mass, Size

__all__ = ["GraspObject", "ObjectShape"]

#: The shapes an object can have.
ObjectShape = Literal["box", "cylinder"]


class GraspObject(BaseModel):
    """A graspable box or cylinder with a mass [kg] and an initial pose."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    shape: ObjectShape
    size: tuple[Size, Size, Size] | None = None
    radius: Size | None = None
    height: Size | None = None
    mass: Mass
    at: tuple[Coordinate, Coordinate, Coordinate]
    yaw_deg: Angle = 0.0

    @model_validator(mode="after")
    def _shape_fields(self) -> GraspObject:
        if self.shape == "box":
            if self.size is None:
                raise ValueError("a box object needs size = [x, y, z] [m]")
            if self.radius is not None or self.height is not None:
                raise ValueError("a box object takes size, not radius or height")
        else:
            if self.radius is None or self.height is None:
                raise ValueError("a cylinder object needs radius and height [m]")
            if self.size is not None:
                raise ValueError("a cylinder object takes radius and height, not size")
        return self

    @property
    def vertical_extent(self) -> float:
        """Height of the object [m]."""
        if self.size is not None:
            return self.size[2]
        assert self.height is not None  # a cylinder has a height (validated)
        return float(self.height)

    @property
    def centre(self) -> np.ndarray:
        """The object's centre [m, world frame]: half its height above ``at``."""
        x, y, z = self.at
        return np.array([x, y, z + self.vertical_extent / 2])

    @property
    def half_width(self) -> float:
        """Radius of the smallest vertical cylinder around the object [m]."""
        if self.size is not None:
            return 0.5 * math.hypot(self.size[0], self.size[1])
        assert self.radius is not None  # a cylinder has a radius (validated)
        return float(self.radius)

    def describe(self) -> str:
        """A one-line summary in the file's units."""
        if self.size is not None:
            shape = f"box {self.size[0]:g} × {self.size[1]:g} × {self.size[2]:g} m"
        else:
            shape = f"cylinder r {self.radius:g} m, h {self.height:g} m"
        x, y, z = self.at
        return f"{shape}, {self.mass:g} kg at ({x:g}, {y:g}, {z:g}) yaw {self.yaw_deg:g}°"
