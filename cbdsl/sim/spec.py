"""What a simulator backend needs to know: the robot, the world and the faults, narrowly.

This is a *port*. The project's ``RobotModel`` (Pinocchio) and ``World`` (world
files) are richer; an adapter maps them onto these few frozen models, and the
backends depend on nothing else. Every quantity carries its unit in the field's
docstring; every bound is checked when the model is built, so a backend never
meets a negative mass or an arm whose joint limits cross.

* :class:`DifferentialBaseSpec` / :class:`HolonomicBaseSpec` (the union
  :data:`BaseSpec`): footprint, height, mass, drive limits.
* :class:`ArmSpec`: joints, limits and two callables, ``link_segments`` and
  ``ee_position``, that give the arm's capsules and end effector in the world.
* :class:`GripperSpec`, :class:`ObstacleSpec` (a prism: polygon × [z_min, z_max]),
  :class:`ObjectSpec` (a graspable box).
* :class:`PerturbationSpec`: sensor noise and timed faults (:data:`Perturbation`),
  defined with the world files (:mod:`cbdsl.world.perturbations`, a world may list
  its own) and re-exported here as part of the port.
* :class:`SimSpec` bundles them with the bounds, start state, seed and step.

:class:`QLayout` says where each resource sits in the control-coordinate vector
``q``: base pose ``(x, y, θ)`` first, then the arm joints, then the gripper.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from cbdsl.errors import CbdslError, Diagnostic
from cbdsl.geometry.polygon import (
    Point,
    ccw,
    contains_point,
    convex_pieces,
    is_convex,
    polygon_moment,
    polygon_problem,
)
from cbdsl.world.perturbations import (
    BaseImpulse,
    JointDisplacement,
    ObjectMove,
    Perturbation,
    PerturbationSpec,
    Saturation,
    SensorNoise,
)

__all__ = [
    "ArmSpec",
    "BaseImpulse",
    "BaseSpec",
    "BaseSpecCommon",
    "DifferentialBaseSpec",
    "GRAVITY",
    "GripperSpec",
    "HolonomicBaseSpec",
    "JointDisplacement",
    "ObjectMove",
    "ObjectSpec",
    "ObstacleSpec",
    "Perturbation",
    "PerturbationSpec",
    "QLayout",
    "Saturation",
    "SensorNoise",
    "SimSpec",
    "SimSpecError",
    "WALL_THICKNESS",
    "bounds_walls",
]

#: Standard gravity [m/s²]; it sets the wheels' traction limit μ·m·g.
GRAVITY = 9.81

_FROZEN = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

Point2 = tuple[float, float]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class SimSpecError(CbdslError):
    """A simulator spec that is inconsistent (bad bounds, start pose inside a wall, …)."""


def _polygon(value: tuple[Point2, ...], what: str) -> tuple[Point2, ...]:
    if len(value) < 3:
        raise ValueError(f"{what} needs at least 3 vertices, not {len(value)}")
    problem = polygon_problem(value)
    if problem is not None:
        raise ValueError(f"{what} must be a simple polygon: {problem}")
    return ccw(value)


#: Thickness of the boxes that wall the world in [m]: far more than any step's motion.
WALL_THICKNESS = 1.0


def bounds_walls(bounds: tuple[float, float, float, float]) -> list[tuple[Point, ...]]:
    """Four boxes :data:`WALL_THICKNESS` thick just outside ``bounds`` (x0, y0, x1, y1) [m]."""
    x0, y0, x1, y1 = (float(v) for v in bounds)
    t = WALL_THICKNESS

    def box(a: float, b: float, c: float, d: float) -> tuple[Point, ...]:
        return ((a, b), (c, b), (c, d), (a, d))

    return [
        box(x0 - t, y0 - t, x0, y1 + t),
        box(x1, y0 - t, x1 + t, y1 + t),
        box(x0, y0 - t, x1, y0),
        box(x0, y1, x1, y1 + t),
    ]


# ---------------------------------------------------------------------------- base


class BaseSpecCommon(BaseModel):
    """What every mobile base has: a footprint, a height, a mass and acceleration limits."""

    model_config = _FROZEN

    footprint_radius: Positive | None = None
    """Radius of a circular footprint [m] (the Pioneer2's swing radius is 0.26 m)."""
    footprint_polygon: tuple[Point2, ...] | None = None
    """A convex footprint in the base frame [m] (x forward), instead of a radius."""
    height: Positive
    """Top of the base above the floor [m]; obstacles starting below it block the base."""
    mass: Positive
    """Mass of the base with its arm [kg]."""
    max_linear_acceleration: Positive
    """Limit on the change of the forward (or planar) speed setpoint [m/s²]."""
    max_angular_acceleration: Positive
    """Limit on the change of the turn-rate setpoint [rad/s²]."""
    traction: Positive = 0.8
    """Wheel–floor friction coefficient μ: the drive pushes with at most μ·m·g [N]."""

    @field_validator("footprint_polygon")
    @classmethod
    def _convex_footprint(cls, value: tuple[Point2, ...] | None) -> tuple[Point2, ...] | None:
        if value is None:
            return None
        poly = _polygon(value, "footprint_polygon")
        if not is_convex(poly):
            raise ValueError("footprint_polygon must be convex")
        return poly

    @model_validator(mode="after")
    def _one_footprint(self) -> BaseSpecCommon:
        if (self.footprint_radius is None) == (self.footprint_polygon is None):
            raise ValueError("give exactly one of footprint_radius and footprint_polygon")
        return self

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest origin-centred circle holding the footprint [m]."""
        if self.footprint_radius is not None:
            return self.footprint_radius
        return max(math.hypot(x, y) for x, y in self.footprint_polygon or ())

    @property
    def min_width(self) -> float:
        """The footprint's smallest width [m]: the largest move that cannot jump a thin wall, ×2."""
        if self.footprint_radius is not None:
            return 2.0 * self.footprint_radius
        poly = self.footprint_polygon or ()
        best = math.inf
        for i in range(len(poly)):
            (ax, ay), (bx, by) = poly[i], poly[(i + 1) % len(poly)]
            length = math.hypot(bx - ax, by - ay)
            if length == 0:
                continue
            nx, ny = (by - ay) / length, (ax - bx) / length
            best = min(best, max(abs((x - ax) * nx + (y - ay) * ny) for x, y in poly))
        return best

    @property
    def moment(self) -> float:
        """Moment of inertia about the base origin [kg·m²], as a uniform disc or lamina."""
        if self.footprint_radius is not None:
            return 0.5 * self.mass * self.footprint_radius**2
        return polygon_moment(self.mass, self.footprint_polygon or ())

    @property
    def traction_lever(self) -> float:
        """Lever arm of the wheels' friction about the centre [m]; see :attr:`max_torque`."""
        return 0.5 * self.bounding_radius

    @property
    def max_force(self) -> float:
        """Most the wheels can push the base with, μ·m·g [N]."""
        return self.traction * self.mass * GRAVITY

    @property
    def max_torque(self) -> float:
        """Most the wheels can turn the base with, μ·m·g·lever [N·m]."""
        return self.max_force * self.traction_lever


class DifferentialBaseSpec(BaseSpecCommon):
    """Two driven wheels on one axle (the Pioneer2): non-holonomic, tracked by a look-ahead law."""

    drive: Literal["differential"] = "differential"
    wheel_base: Positive
    """Distance between the wheels [m]."""
    max_wheel_speed: Positive
    """Limit on each wheel's rim speed [m/s]."""
    lookahead: Positive = 0.15
    """Distance d ahead of the axle of the point whose velocity is controlled [m]."""

    @property
    def traction_lever(self) -> float:
        return 0.5 * self.wheel_base


class HolonomicBaseSpec(BaseSpecCommon):
    """An omnidirectional base: takes the planar velocity directly, within body-frame limits."""

    drive: Literal["holonomic"] = "holonomic"
    max_velocity: tuple[Positive, Positive, Positive]
    """Limits on the body-frame velocity (forward [m/s], left [m/s], turn [rad/s])."""


#: A base is one of the two drives, told apart by ``drive``.
BaseSpec = Annotated[DifferentialBaseSpec | HolonomicBaseSpec, Field(discriminator="drive")]


# ---------------------------------------------------------------------------- arm

SegmentsFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
PointFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


class ArmSpec(BaseModel):
    """A kinematic arm: its joints with limits, and its geometry as two callables.

    ``link_segments(q_arm, base_pose)`` returns the world-frame end points of
    every link, shape ``(n_links, 2, 3)`` [m]; with :attr:`link_radii` they are
    the arm's collision capsules. ``ee_position(q_arm, base_pose)`` returns the
    end effector (the point between the gripper's fingers) [m]. ``base_pose`` is
    ``(x [m], y [m], θ [rad])``. The arm must be rigidly mounted on the base:
    backends evaluate both callables at the identity pose, cache the result per
    ``q_arm`` and move it with the base themselves.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    joint_names: tuple[str, ...] = Field(min_length=1)
    lower: tuple[float, ...]
    """Lower joint limits [rad]."""
    upper: tuple[float, ...]
    """Upper joint limits [rad]."""
    velocity_limits: tuple[Positive, ...]
    """Joint rate limits [rad/s]."""
    link_radii: tuple[Positive, ...] = Field(min_length=1)
    """Radius of each link's capsule [m]."""
    reach: Positive | None = None
    """An upper bound [m] on the horizontal distance from the base origin of any point of any
    capsule (radius included), over *all* joint angles. While every obstacle is farther than
    that, backends skip the arm's geometry even as it moves. ``None``: never skip."""
    link_segments: SegmentsFn
    ee_position: PointFn

    @model_validator(mode="after")
    def _consistent(self) -> ArmSpec:
        n = len(self.joint_names)
        if len(set(self.joint_names)) != n:
            raise ValueError("joint_names must be distinct")
        for name, values in (
            ("lower", self.lower),
            ("upper", self.upper),
            ("velocity_limits", self.velocity_limits),
        ):
            if len(values) != n:
                raise ValueError(f"{name} needs one entry per joint ({n}), not {len(values)}")
        for j, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if not lo < hi:
                raise ValueError(f"joint {self.joint_names[j]}: lower ({lo}) must be below upper")
        q = 0.5 * (np.array(self.lower) + np.array(self.upper))
        pose = np.zeros(3)
        segments = np.asarray(self.link_segments(q, pose), dtype=float)
        if segments.shape != (len(self.link_radii), 2, 3) or not np.all(np.isfinite(segments)):
            raise ValueError(
                f"link_segments must return finite points of shape ({len(self.link_radii)}, 2, 3)"
                f" (one segment per link radius), not {segments.shape}"
            )
        if self.reach is not None:
            radii = np.array(self.link_radii)[:, None]
            extent = np.hypot(segments[..., 0], segments[..., 1]) + radii
            if extent.max() > self.reach:
                raise ValueError(
                    f"reach ({self.reach} m) is not a bound: a link reaches {extent.max():.3f} m"
                    " from the base origin at mid-range"
                )
        ee = np.asarray(self.ee_position(q, pose), dtype=float)
        if ee.shape != (3,) or not np.all(np.isfinite(ee)):
            raise ValueError(f"ee_position must return 3 finite coordinates, not {ee.shape}")
        return self

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def middle(self) -> tuple[float, ...]:
        """The middle of every joint's range [rad], the default start."""
        return tuple(0.5 * (lo + hi) for lo, hi in zip(self.lower, self.upper, strict=True))


class GripperSpec(BaseModel):
    """A one-degree-of-freedom parallel gripper (the Edubot's fingers part 5 cm)."""

    model_config = _FROZEN

    opening_range: tuple[NonNegative, Positive]
    """Fully closed and fully open finger separation [m]."""
    speed: Positive
    """Finger separation rate [m/s]."""
    reach_tolerance: Positive
    """How near the end effector an object's centre must be to be grasped [m]."""
    payload_on_base: bool = True
    """Whether a held object's mass is added to the base's (it is carried by the robot)."""

    @model_validator(mode="after")
    def _range(self) -> GripperSpec:
        if not self.opening_range[0] < self.opening_range[1]:
            raise ValueError("opening_range must be (closed, open) with closed < open")
        return self


# ---------------------------------------------------------------------------- world


class ObstacleSpec(BaseModel):
    """A vertical prism: a simple polygon footprint [m] extruded from ``z_min`` to ``z_max`` [m].

    It blocks the base when it starts below the base's top (``z_min < height``);
    every obstacle can collide with the arm (a shelf above the base is arm-only).
    """

    model_config = _FROZEN

    name: str = Field(min_length=1)
    polygon: tuple[Point2, ...]
    z_min: float = 0.0
    """Bottom of the prism above the floor [m]."""
    z_max: float
    """Top of the prism [m]; objects released above it come to rest on it."""

    @field_validator("polygon")
    @classmethod
    def _simple(cls, value: tuple[Point2, ...]) -> tuple[Point2, ...]:
        return _polygon(value, "polygon")

    @model_validator(mode="after")
    def _heights(self) -> ObstacleSpec:
        if not self.z_min < self.z_max:
            raise ValueError(f"z_min ({self.z_min}) must be below z_max ({self.z_max})")
        return self

    def contains_xy(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` [m] lies in the footprint (boundary included)."""
        return contains_point(self.polygon, x, y)


class ObjectSpec(BaseModel):
    """A graspable box. The gripper closes across its smallest side, :attr:`grip_width`."""

    model_config = _FROZEN

    name: str = Field(min_length=1)
    size: tuple[Positive, Positive, Positive]
    """Box sides (x, y, z) [m]."""
    mass: Positive
    """[kg]"""
    position: tuple[float, float] | tuple[float, float, float]
    """Centre (x, y) [m], or (x, y, z) [m]; without z it rests on what is beneath it."""

    @property
    def grip_width(self) -> float:
        """Finger separation when holding the box [m]: its smallest side."""
        return min(self.size)


# ---------------------------------------------------------------------------- faults


# ---------------------------------------------------------------------------- layout


@dataclass(frozen=True)
class QLayout:
    """Where each resource lives in ``q`` (control coordinates) and what each entry is called."""

    names: tuple[str, ...]
    base: slice | None
    arm: slice | None
    gripper: int | None

    @property
    def size(self) -> int:
        return len(self.names)


# ---------------------------------------------------------------------------- bundle


class SimSpec(BaseModel):
    """Everything a backend simulates, checked for consistency as a whole.

    A spec may leave out the base (a fixed arm, mounted at ``start_pose``), the
    arm or the gripper (which needs an arm). ``bounds`` are walls around the world.
    """

    model_config = _FROZEN

    base: BaseSpec | None = None
    arm: ArmSpec | None = None
    gripper: GripperSpec | None = None
    obstacles: tuple[ObstacleSpec, ...] = ()
    objects: tuple[ObjectSpec, ...] = ()
    bounds: tuple[float, float, float, float] | None = None
    """World walls (x_min, y_min, x_max, y_max) [m]; required with a base."""
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Base pose at reset (x [m], y [m], θ [rad]); the arm's mount when there is no base."""
    start_arm: tuple[float, ...] | None = None
    """Arm joints at reset [rad]; the middle of their ranges when omitted."""
    start_gripper: float | None = None
    """Gripper opening at reset [m]; fully open when omitted."""
    perturbations: PerturbationSpec = PerturbationSpec()
    seed: int = 0
    """Default seed of :meth:`Backend.reset`."""
    dt: float = Field(0.005, gt=0, le=0.05)
    """Physics step [s]; keep it well below the control period."""

    @model_validator(mode="after")
    def _consistent(self) -> SimSpec:
        self._check_names()
        self._check_start()
        self._check_perturbations()
        return self

    def _check_names(self) -> None:
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names) or "bounds" in names:
            raise ValueError("obstacle names must be distinct and not 'bounds' (the world walls)")
        objects = [o.name for o in self.objects]
        if len(set(objects)) != len(objects):
            raise ValueError("object names must be distinct")
        if self.gripper is not None and self.arm is None:
            raise ValueError("a gripper needs an arm to hold it")

    def _check_start(self) -> None:
        if self.arm is not None and self.start_arm is not None:
            if len(self.start_arm) != self.arm.n_joints:
                raise ValueError(
                    f"start_arm needs one angle per joint ({self.arm.n_joints}), "
                    f"not {len(self.start_arm)}"
                )
            for name, q, lo, hi in zip(
                self.arm.joint_names, self.start_arm, self.arm.lower, self.arm.upper, strict=True
            ):
                if not lo <= q <= hi:
                    raise ValueError(f"start_arm: joint {name} = {q} is outside [{lo}, {hi}]")
        if self.gripper is not None and self.start_gripper is not None:
            lo, hi = self.gripper.opening_range
            if not lo <= self.start_gripper <= hi:
                raise ValueError(f"start_gripper {self.start_gripper} is outside [{lo}, {hi}]")
        if self.base is None:
            return
        if self.bounds is None:
            raise ValueError("a mobile base needs bounds (x_min, y_min, x_max, y_max)")
        x0, y0, x1, y1 = self.bounds
        if not (x0 < x1 and y0 < y1):
            raise ValueError("bounds must be (x_min, y_min, x_max, y_max) with min < max")
        from cbdsl.sim.geometry import footprint_clearances

        walls = self.base_walls
        clearance = footprint_clearances(self.start_pose, self.base, [p for _, p in walls])
        for (name, _), c in zip(walls, clearance, strict=True):
            if c < 0:
                raise ValueError(f"the base's footprint at start_pose overlaps {name!r}")

    def _check_perturbations(self) -> None:
        joints = self.arm.joint_names if self.arm else ()
        objects = tuple(o.name for o in self.objects)
        for p in self.perturbations.events:
            if isinstance(p, BaseImpulse) and self.base is None:
                raise ValueError("a base_impulse needs a mobile base")
            if isinstance(p, JointDisplacement) and p.joint not in joints:
                raise ValueError(f"joint_displacement: no joint {p.joint!r}; joints: {joints}")
            if isinstance(p, ObjectMove) and p.object not in objects:
                raise ValueError(f"object_move: no object {p.object!r}; objects: {objects}")

    @classmethod
    def checked(cls, data: Mapping[str, Any] | None = None, **fields: Any) -> SimSpec:
        """Build and validate a spec, raising :class:`SimSpecError` (never pydantic's error)."""
        try:
            return cls.model_validate({**(data or {}), **fields})
        except ValidationError as exc:
            diagnostics = []
            for e in exc.errors(include_url=False):
                where = ".".join(str(p) for p in e["loc"] if not str(p).startswith("function"))
                message = e["msg"].removeprefix("Value error, ")
                diagnostics.append(Diagnostic(message=f"{where}: {message}" if where else message))
            raise SimSpecError.from_diagnostics(diagnostics) from None

    @property
    def base_obstacles(self) -> tuple[ObstacleSpec, ...]:
        """The obstacles that block the base: those starting below its top."""
        if self.base is None:
            return ()
        return tuple(o for o in self.obstacles if o.z_min < self.base.height and o.z_max > 0)

    @property
    def base_walls(self) -> tuple[tuple[str, tuple[Point, ...]], ...]:
        """What the base runs into, as named convex polygons [m]: the world's walls, then
        the pieces of every base obstacle (a non-convex footprint is cut into triangles).
        """
        if self.base is None or self.bounds is None:
            return ()
        walls = [("bounds", box) for box in bounds_walls(self.bounds)]
        for o in self.base_obstacles:
            walls += [(o.name, piece) for piece in convex_pieces(o.polygon)]
        return tuple(walls)

    @property
    def layout(self) -> QLayout:
        names: list[str] = []
        base = arm = None
        gripper = None
        if self.base is not None:
            names += ["x", "y", "theta"]
            base = slice(0, 3)
        if self.arm is not None:
            arm = slice(len(names), len(names) + self.arm.n_joints)
            names += list(self.arm.joint_names)
        if self.gripper is not None:
            gripper = len(names)
            names.append("gripper")
        return QLayout(names=tuple(names), base=base, arm=arm, gripper=gripper)
