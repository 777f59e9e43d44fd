"""Named targets: where the base should go, where the end effector should be, postures.

A world file's ``[targets.NAME]`` tables share one namespace with its objects and
obstacles. The key that holds the geometry says what kind of target it is:

=============  ==========================================  ==========================
key            meaning                                     used by
=============  ==========================================  ==========================
``base``       a base position ``[x, y]`` [m], optionally  the base's 2-D C-space
               with ``heading_deg`` (a pose)
``point``      an end-effector point ``[x, y, z]`` [m]     the arm's Cartesian side
``line``       a segment ``[[x, y, z], [x, y, z]]`` [m]    the arm (hold a line)
``box``        a region ``[[min xyz], [max xyz]]`` [m]     the arm (reach a region)
``sphere``     a region ``[x, y, z]`` with ``radius`` [m]  the arm (reach a region)
``joints_deg`` a joint posture [deg], for any robot or     the arm's joint space
               keyed per robot name (``joints_deg.tiago``)
=============  ==========================================  ==========================

All coordinates are in the world frame. Angles are written in degrees (keys end
in ``_deg``) and read in radians through :attr:`BaseTarget.heading` and
:meth:`PostureTarget.joints`. A target may carry a ``tolerance`` [m]: how close
counts as reached; the C-space mappings use it when the caller gives none.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator

from cbdsl.errors import BindingError
from cbdsl.world.limits import MAX_NAMED, Angle, Coordinate, Size
from cbdsl.world.limits import Tolerance as ToleranceValue

__all__ = [
    "APPROACH_DIRECTIONS",
    "BaseTarget",
    "BoxTarget",
    "CartesianTarget",
    "LineTarget",
    "PointTarget",
    "PostureTarget",
    "SphereTarget",
    "TARGET_KEYS",
    "Target",
    "TargetKind",
    "target_kind",
]

Point2 = tuple[Coordinate, Coordinate]
Point3 = tuple[Coordinate, Coordinate, Coordinate]
Tolerance = ToleranceValue | None

#: The approach directions the notation names (``H^<Manip>φ(grasp, approach=down)``), in
#: the world frame, x east, y north, z up (ROS REP 103).
APPROACH_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "down": (0.0, 0.0, -1.0),
    "up": (0.0, 0.0, 1.0),
    "east": (1.0, 0.0, 0.0),
    "west": (-1.0, 0.0, 0.0),
    "north": (0.0, 1.0, 0.0),
    "south": (0.0, -1.0, 0.0),
}

#: The kind of a target, named by the key that holds its geometry.
TargetKind = Literal["base", "point", "line", "box", "sphere", "posture"]

#: File key → kind. Exactly one of these keys appears in a ``[targets.NAME]`` table.
TARGET_KEYS: dict[str, TargetKind] = {
    "base": "base",
    "point": "point",
    "line": "line",
    "box": "box",
    "sphere": "sphere",
    "joints_deg": "posture",
}


class BaseTarget(BaseModel):
    """A base position ``base = [x, y]`` [m], with an optional ``heading_deg`` (a pose).

    With ``follows = "cup"`` the position moves with that object as the robot senses
    it: at run time it is ``base`` plus the object's horizontal displacement from where
    the world file puts it (the heading stays), so a base sent to a pick-up pose beside
    a cup that was carried off drives to the pose beside where the cup is. Checks and
    the first map use ``base``.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    base: Point2
    heading_deg: Angle | None = None
    tolerance: Tolerance = None
    #: the object whose sensed displacement the position follows (a name in ``objects``)
    follows: str | None = None

    @property
    def kind(self) -> TargetKind:
        return "base"

    @property
    def position(self) -> np.ndarray:
        """``(x, y)`` [m]."""
        return np.array(self.base, dtype=float)

    @property
    def heading(self) -> float | None:
        """The heading θ [rad], or ``None`` when only a position is asked for."""
        return None if self.heading_deg is None else math.radians(self.heading_deg)

    def describe(self) -> str:
        x, y = self.base
        head = "" if self.heading_deg is None else f" heading {self.heading_deg:g}°"
        follows = f", following {self.follows!r}" if self.follows else ""
        return f"base ({x:g}, {y:g}){head}{follows}"

    def displaced(self, offset: np.ndarray) -> BaseTarget:
        """The same target with its position moved by ``offset[:2]`` [m]."""
        base = tuple(float(v) for v in np.asarray(self.base, dtype=float) + offset[:2])
        return self.model_copy(update={"base": base})


class PointTarget(BaseModel):
    """An end-effector point ``point = [x, y, z]`` [m, world frame].

    With ``follows = "cup"`` the point moves with that object as the robot senses it:
    at run time it is ``point`` plus the object's displacement from where the world
    file puts it, so a hand sent to grasp a cup that was knocked aside goes to where
    the cup is. Checks and the first maps use ``point``.

    With ``approach = [x, y, z]`` (a direction, world frame) the hand must also come
    in along that direction, within ``approach_tolerance_deg``: ``[0, 0, -1]`` is from
    above. The hand's approach axis is the direction of the arm's last link, into the
    end effector (:mod:`cbdsl.cspace.approach`).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    point: Point3
    tolerance: Tolerance = None
    #: the object whose sensed displacement the point follows (a name in ``objects``)
    follows: str | None = None
    #: the direction the hand comes in along (world frame; any length but zero)
    approach: Point3 | None = None
    #: how far the hand's approach axis may stray from ``approach`` [deg]
    approach_tolerance_deg: float = Field(10.0, gt=0.0, le=90.0)

    @field_validator("approach")
    @classmethod
    def _nonzero(cls, v: Point3 | None) -> Point3 | None:
        if v is not None and math.hypot(*v) < 1e-9:
            raise ValueError("an approach direction needs a length; [0, 0, -1] is from above")
        return v

    def with_approach(self, direction: str | None, tolerance_deg: float | None) -> PointTarget:
        """The target with the approach a policy's keywords set (a named direction of
        :data:`APPROACH_DIRECTIONS`, a tolerance [deg]); ``None`` keeps the file's."""
        update: dict[str, Any] = {}
        if direction is not None:
            update["approach"] = APPROACH_DIRECTIONS[direction]
        if tolerance_deg is not None:
            update["approach_tolerance_deg"] = float(tolerance_deg)
        return self.model_copy(update=update) if update else self

    @property
    def approach_axis(self) -> np.ndarray | None:
        """``approach`` as a unit vector, or ``None``."""
        if self.approach is None:
            return None
        a = np.array(self.approach, dtype=float)
        return a / np.linalg.norm(a)

    @property
    def approach_tolerance(self) -> float:
        """``approach_tolerance_deg`` [rad]."""
        return math.radians(self.approach_tolerance_deg)

    @property
    def kind(self) -> TargetKind:
        return "point"

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of the target's bounding box [m]."""
        p = np.array(self.point, dtype=float)
        return p, p.copy()

    def describe(self) -> str:
        follows = f", following {self.follows!r}" if self.follows else ""
        approach = ""
        if self.approach is not None:
            approach = f", approach {_fmt3(self.approach)} within {self.approach_tolerance_deg:g}°"
        return f"point {_fmt3(self.point)}{approach}{follows}"

    def displaced(self, offset: np.ndarray) -> PointTarget:
        """The same target with its point moved by ``offset`` [m]."""
        point = tuple(float(v) for v in np.asarray(self.point, dtype=float) + offset)
        return self.model_copy(update={"point": point})


class LineTarget(BaseModel):
    """A segment ``line = [[x, y, z], [x, y, z]]`` [m] the end effector should hold."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    line: tuple[Point3, Point3]
    tolerance: Tolerance = None

    @field_validator("line")
    @classmethod
    def _distinct(cls, line: tuple[Point3, Point3]) -> tuple[Point3, Point3]:
        if line[0] == line[1]:
            raise ValueError("a line needs two distinct end points (use 'point' for one)")
        return line

    @property
    def kind(self) -> TargetKind:
        return "line"

    @property
    def start(self) -> np.ndarray:
        return np.array(self.line[0], dtype=float)

    @property
    def end(self) -> np.ndarray:
        return np.array(self.line[1], dtype=float)

    @property
    def length(self) -> float:
        """Length of the segment [m]."""
        return float(np.linalg.norm(self.end - self.start))

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.minimum(self.start, self.end), np.maximum(self.start, self.end)

    def describe(self) -> str:
        a, b = self.line
        return f"line {_fmt3(a)} → {_fmt3(b)}, {self.length:.3g} m"


class BoxTarget(BaseModel):
    """An axis-aligned region ``box = [[x, y, z]_min, [x, y, z]_max]`` [m]."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    box: tuple[Point3, Point3]
    tolerance: Tolerance = None

    @field_validator("box")
    @classmethod
    def _ordered(cls, box: tuple[Point3, Point3]) -> tuple[Point3, Point3]:
        lo, hi = box
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ValueError(
                f"box corners must be [min, max] with min < max on every axis; got "
                f"{_fmt3(lo)} and {_fmt3(hi)}"
            )
        return box

    @property
    def kind(self) -> TargetKind:
        return "box"

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.box[0], dtype=float), np.array(self.box[1], dtype=float)

    @property
    def centre(self) -> np.ndarray:
        lo, hi = self.bounds
        return (lo + hi) / 2

    def describe(self) -> str:
        return f"box {_fmt3(self.box[0])} – {_fmt3(self.box[1])}"


class SphereTarget(BaseModel):
    """A ball ``sphere = [x, y, z]`` [m] of ``radius`` [m]."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    sphere: Point3
    radius: Size
    tolerance: Tolerance = None

    @property
    def kind(self) -> TargetKind:
        return "sphere"

    @property
    def centre(self) -> np.ndarray:
        return np.array(self.sphere, dtype=float)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.centre - self.radius, self.centre + self.radius

    def describe(self) -> str:
        return f"sphere {_fmt3(self.sphere)} radius {self.radius:g} m"


JointsDeg = Annotated[tuple[Angle, ...], Field(max_length=64)]


class PostureTarget(BaseModel):
    """A joint posture [deg]: one vector for any robot, or a table robot name → vector.

    The world does not know the robots; :meth:`joints` resolves the vector for a
    robot by name and the binding stage checks its length against the arm.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    joints_deg: (
        Annotated[JointsDeg, Field(min_length=1)]
        | Annotated[dict[str, JointsDeg], Field(max_length=MAX_NAMED)]
    )

    @field_validator("joints_deg")
    @classmethod
    def _nonempty(cls, joints: JointsDeg | dict[str, JointsDeg]) -> Any:
        if isinstance(joints, dict):
            if not joints:
                raise ValueError("joints_deg needs at least one robot's joint values")
            empty = [name for name, values in joints.items() if not values]
            if empty:
                raise ValueError(f"joints_deg.{empty[0]} has no joint values")
        return joints

    @property
    def kind(self) -> TargetKind:
        return "posture"

    @property
    def robots(self) -> tuple[str, ...]:
        """The robots with their own values (empty when one vector serves every robot)."""
        return tuple(self.joints_deg) if isinstance(self.joints_deg, dict) else ()

    def joints(self, robot: str | None = None, *, name: str = "posture") -> tuple[float, ...]:
        """The joint angles [rad] for ``robot`` (any robot when the posture has one vector).

        Raises :class:`~cbdsl.errors.BindingError` naming the robots it has values
        for when the posture is keyed per robot and ``robot`` is not among them.
        """
        if isinstance(self.joints_deg, dict):
            if robot not in self.joints_deg:
                raise BindingError(
                    f"posture {name!r} has no joint values for robot {robot!r}",
                    choices=tuple(self.joints_deg),
                )
            values = self.joints_deg[robot]
        else:
            values = self.joints_deg
        return tuple(math.radians(v) for v in values)

    def describe(self) -> str:
        if isinstance(self.joints_deg, dict):
            return f"posture for {', '.join(self.joints_deg)}"
        values = ", ".join(f"{v:g}" for v in self.joints_deg)
        return f"posture {len(self.joints_deg)} joints [{values}]°"


def _fmt3(p: Point3) -> str:
    return f"({p[0]:g}, {p[1]:g}, {p[2]:g})"


#: An end-effector target in the world frame: what the arm's Cartesian mapping takes.
CartesianTarget = PointTarget | LineTarget | BoxTarget | SphereTarget


def target_kind(value: Any) -> str | None:
    """The tag of a raw ``[targets.NAME]`` table (or of a target model), or ``None``.

    Tags are bracketed (``"[line]"``) on purpose: the world-file loader drops
    bracketed union tags from error locations, so an error in a line target is
    reported at ``targets.NAME.line``, not ``targets.NAME.line.line``.
    """
    if isinstance(value, dict):
        present = [kind for key, kind in TARGET_KEYS.items() if key in value]
        return f"[{present[0]}]" if len(present) == 1 else None
    kind = getattr(value, "kind", None)
    return f"[{kind}]" if kind in TARGET_KEYS.values() else None


#: Any target, told apart by the key that holds its geometry.
Target = Annotated[
    Annotated[BaseTarget, Tag("[base]")]
    | Annotated[PointTarget, Tag("[point]")]
    | Annotated[LineTarget, Tag("[line]")]
    | Annotated[BoxTarget, Tag("[box]")]
    | Annotated[SphereTarget, Tag("[sphere]")]
    | Annotated[PostureTarget, Tag("[posture]")],
    Discriminator(
        target_kind,
        custom_error_type="target_kind",
        custom_error_message=(
            "a target needs exactly one of the keys base, point, line, box, sphere or joints_deg"
        ),
    ),
]
