"""The numeric bounds of robot files and the budgets of their grids.

A robot file is input from anyone. Every number in it has a finite, stated range
that pydantic checks when the file is validated, so an absurd value (a mass of
10⁸⁰ kg, a top speed of 10³⁰⁰ m/s, a base grid of 10⁶² cells) is reported at
its key, naming the limit, before Pinocchio, the C-space mappings or the
simulator allocate anything for it. ``docs/limits.md`` lists them.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

__all__ = [
    "AngularAcceleration",
    "AngularVelocity",
    "JointValue",
    "Length",
    "LinearAcceleration",
    "LinearVelocity",
    "MAX_ANGULAR_ACCELERATION",
    "MAX_ANGULAR_VELOCITY",
    "MAX_ARM_GRID_CELLS",
    "MAX_BASE_GRID_CELLS",
    "MAX_CELLS_PER_DIMENSION",
    "MAX_JOINT_VALUE",
    "MAX_LENGTH",
    "MAX_LINEAR_ACCELERATION",
    "MAX_LINEAR_VELOCITY",
    "MAX_MASS",
    "MAX_OFFSET",
    "MAX_VOXEL_CELLS",
    "MAX_VOXEL_SIZE",
    "MIN_VOXEL_SIZE",
    "Mass",
    "Offset",
]

#: The largest size of a base, link or footprint [m].
MAX_LENGTH = 100.0
#: The largest |offset| of a frame or mount [m], and |angle| of an ``rpy`` [rad].
MAX_OFFSET = 100.0
#: The largest |joint value| (positions, limits, neutral, grid ranges) [rad] or [m].
MAX_JOINT_VALUE = 1_000.0
#: The heaviest base [kg].
MAX_MASS = 100_000.0
#: The fastest base [m/s] and joint or gripper [rad/s or m/s].
MAX_LINEAR_VELOCITY = 100.0
#: The largest base acceleration [m/s²].
MAX_LINEAR_ACCELERATION = 1_000.0
#: The fastest base turn and joint [rad/s].
MAX_ANGULAR_VELOCITY = 100.0
#: The largest angular acceleration [rad/s²].
MAX_ANGULAR_ACCELERATION = 1_000.0
#: The most cells along one grid dimension.
MAX_CELLS_PER_DIMENSION = 65_536
#: The most cells of a base grid (x × y): 2048² cells, 72 MiB of field arrays.
MAX_BASE_GRID_CELLS = 2048 * 2048
#: The most cells of an arm grid: its lookup tables stay within 2 GiB.
MAX_ARM_GRID_CELLS = 1 << 24
#: The most voxels of an arm's voxel map (``resources.Manip.voxels``): 16 MiB per mask.
MAX_VOXEL_CELLS = 1 << 24
#: The smallest and largest voxel edge [m] of an arm's voxel map.
MIN_VOXEL_SIZE = 0.002
MAX_VOXEL_SIZE = 0.5

Length = Annotated[float, Field(gt=0, le=MAX_LENGTH)]
Offset = Annotated[float, Field(ge=-MAX_OFFSET, le=MAX_OFFSET)]
JointValue = Annotated[float, Field(ge=-MAX_JOINT_VALUE, le=MAX_JOINT_VALUE)]
Mass = Annotated[float, Field(gt=0, le=MAX_MASS)]
LinearVelocity = Annotated[float, Field(gt=0, le=MAX_LINEAR_VELOCITY)]
LinearAcceleration = Annotated[float, Field(gt=0, le=MAX_LINEAR_ACCELERATION)]
AngularVelocity = Annotated[float, Field(gt=0, le=MAX_ANGULAR_VELOCITY)]
AngularAcceleration = Annotated[float, Field(gt=0, le=MAX_ANGULAR_ACCELERATION)]
