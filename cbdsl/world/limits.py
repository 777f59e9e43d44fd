"""The numeric bounds of world files: every number has a finite, stated range.

A world file is input from anyone. Pydantic checks each of these bounds when the
file is validated, so an absurd value (``tolerance = 1e300``, a mass of 10⁸⁰ kg,
a coordinate of 10³⁰⁰ m) is reported at its key, naming the limit, before any
mapping, field or simulator allocates anything for it. ``docs/limits.md`` lists
them with the other resource budgets.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

__all__ = [
    "Angle",
    "Coordinate",
    "Impulse",
    "MAX_ANGLE_DEG",
    "MAX_COORDINATE",
    "MAX_EVENTS",
    "MAX_IMPULSE",
    "MAX_MASS",
    "MAX_NAMED",
    "MAX_NOISE",
    "MAX_SIZE",
    "MAX_TIME",
    "MAX_TOLERANCE",
    "MAX_TOTAL_VERTICES",
    "Mass",
    "Noise",
    "Size",
    "Time",
    "Tolerance",
]

#: The largest |coordinate| of anything in a world [m].
MAX_COORDINATE = 10_000.0
#: The largest size of an object, sphere or obstacle dimension [m].
MAX_SIZE = 1_000.0
#: The widest goal tolerance [m].
MAX_TOLERANCE = 10.0
#: The largest |angle| written in degrees (headings, yaws, postures) [deg].
MAX_ANGLE_DEG = 3_600.0
#: The heaviest object [kg].
MAX_MASS = 10_000.0
#: The latest time of a timed fault [s].
MAX_TIME = 1e6
#: The largest |impulse| of a base shove [N·s] or twist [N·m·s], or joint knock [rad].
MAX_IMPULSE = 1e4
#: The largest sensor-noise standard deviation [m] or [rad].
MAX_NOISE = 10.0
#: The most obstacles, targets or objects of each kind in one world.
MAX_NAMED = 1_000
#: The most timed faults in one world.
MAX_EVENTS = 1_000
#: The most polygon vertices over all of a world's obstacles.
MAX_TOTAL_VERTICES = 50_000

Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
Size = Annotated[float, Field(gt=0, le=MAX_SIZE)]
Tolerance = Annotated[float, Field(gt=0, le=MAX_TOLERANCE)]
Angle = Annotated[float, Field(ge=-MAX_ANGLE_DEG, le=MAX_ANGLE_DEG)]
Mass = Annotated[float, Field(gt=0, le=MAX_MASS)]
Time = Annotated[float, Field(ge=0, le=MAX_TIME)]
Impulse = Annotated[float, Field(ge=-MAX_IMPULSE, le=MAX_IMPULSE)]
Noise = Annotated[float, Field(ge=0, le=MAX_NOISE)]
