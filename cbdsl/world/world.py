"""The world a policy runs in: bounds, obstacles, targets, objects, the start state and
the scenario's perturbations (:mod:`~cbdsl.world.perturbations`).

A world file (``policies/worlds/NAME.toml``) is validated into a frozen
:class:`World`. Validation happens at construction, whether from a file or from
Python, in two layers:

* each table on its own (field bounds, box corners in order, a simple polygon,
  ``z_min < z_max``, exactly one geometry key per target), by the models in
  :mod:`~cbdsl.world.obstacles`, :mod:`~cbdsl.world.targets` and
  :mod:`~cbdsl.world.objects`;
* the world as a whole here: names unique across targets, objects and obstacles
  (one namespace, so a policy's ``B`` means one thing), targets, objects and the
  start inside the bounds and not inside an obstacle, the start posture defined,
  a perturbation's object one of the world's and its new place inside the bounds.

Whole-world problems are raised as pydantic errors at the key they concern, so
the file loader reports each one at its line (``experiment1.toml:14:1: error:
targets.B.base: …``), all of them at once.

"Inside an obstacle" for a base position means inside the footprint of an
obstacle that reaches down to the floor: such an obstacle stops every base. An
obstacle that starts higher stops a base only if the base is taller than its
``z_min``; the base C-space mapping, which knows the robot, rejects a base goal in
it then. For end-effector targets the obstacle's interior is meant: a point on a
table's top face is a valid target, a point inside the table is not.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from cbdsl.errors import BindingError
from cbdsl.geometry import polygon
from cbdsl.source import Span
from cbdsl.world.limits import MAX_NAMED, Angle, Coordinate
from cbdsl.world.objects import GraspObject
from cbdsl.world.obstacles import Obstacle, affects_base
from cbdsl.world.perturbations import ObjectMove, PerturbationSpec
from cbdsl.world.targets import (
    BaseTarget,
    BoxTarget,
    CartesianTarget,
    LineTarget,
    PointTarget,
    PostureTarget,
    SphereTarget,
    Target,
)

__all__ = [
    "Bounds",
    "NAME_PATTERN",
    "StartState",
    "World",
]

#: Names of targets, objects and obstacles: identifiers, so a policy can use them.
NAME_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

Range = tuple[Coordinate, Coordinate]
Loc = tuple[str | int, ...]


class Bounds(BaseModel):
    """The world's extent [m]: 10 m × 10 m × 2 m from the origin unless the file says otherwise."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    x: Range = (0.0, 10.0)
    y: Range = (0.0, 10.0)
    z: Range = (0.0, 2.0)

    @model_validator(mode="after")
    def _ordered(self) -> Bounds:
        for axis in ("x", "y", "z"):
            lo, hi = getattr(self, axis)
            if not lo < hi:
                raise ValueError(f"bounds.{axis}: lower ({lo:g}) must be below upper ({hi:g})")
        return self

    @property
    def lower(self) -> np.ndarray:
        """``(x, y, z)`` lower corner [m]."""
        return np.array([self.x[0], self.y[0], self.z[0]])

    @property
    def upper(self) -> np.ndarray:
        """``(x, y, z)`` upper corner [m]."""
        return np.array([self.x[1], self.y[1], self.z[1]])

    @property
    def floor(self) -> float:
        """Height of the floor [m]: the lower z bound."""
        return self.z[0]

    def contains(self, point: Any) -> bool:
        """Whether a 2-D or 3-D point lies within the bounds (edges included)."""
        p = np.asarray(point, dtype=float)
        n = p.shape[-1]
        return bool(np.all(p >= self.lower[:n]) and np.all(p <= self.upper[:n]))

    def describe(self) -> str:
        return (
            f"x [{self.x[0]:g}, {self.x[1]:g}] m, y [{self.y[0]:g}, {self.y[1]:g}] m, "
            f"z [{self.z[0]:g}, {self.z[1]:g}] m"
        )


class StartState(BaseModel):
    """Where the robot starts: base pose, arm posture (by name or joint values), gripper."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    base: tuple[Coordinate, Coordinate]
    heading_deg: Angle = 0.0
    posture: str | None = None
    joints_deg: Annotated[tuple[Angle, ...], Field(min_length=1, max_length=64)] | None = None
    gripper: float = Field(default=0.0, ge=0.0, le=1.0)

    @model_validator(mode="after")
    def _one_arm_state(self) -> StartState:
        if self.posture is not None and self.joints_deg is not None:
            raise ValueError("give the arm's start as posture or joints_deg, not both")
        return self

    @property
    def heading(self) -> float:
        """Start heading θ [rad]."""
        return math.radians(self.heading_deg)

    @property
    def pose(self) -> np.ndarray:
        """``(x [m], y [m], θ [rad])``."""
        return np.array([self.base[0], self.base[1], self.heading])

    @property
    def joints(self) -> tuple[float, ...] | None:
        """Explicit start joint angles [rad], or ``None`` (a named posture or unspecified)."""
        return None if self.joints_deg is None else tuple(map(math.radians, self.joints_deg))

    def describe(self) -> str:
        x, y = self.base
        arm = ""
        if self.posture is not None:
            arm = f", posture {self.posture}"
        elif self.joints_deg is not None:
            arm = f", joints [{', '.join(f'{v:g}' for v in self.joints_deg)}]°"
        return f"base ({x:g}, {y:g}) heading {self.heading_deg:g}°{arm}, gripper {self.gripper:g} m"


class World(BaseModel):
    """A validated world: bounds, obstacles, targets, objects and the start state.

    Look things up with :meth:`target` (and its typed variants), which raise
    :class:`~cbdsl.errors.BindingError` listing the names that exist.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    name: str = ""
    description: str = ""
    bounds: Bounds = Bounds()
    obstacles: Annotated[dict[str, Obstacle], Field(max_length=MAX_NAMED)] = {}
    targets: Annotated[dict[str, Target], Field(max_length=MAX_NAMED)] = {}
    objects: Annotated[dict[str, GraspObject], Field(max_length=MAX_NAMED)] = {}
    start: StartState
    perturbations: PerturbationSpec = PerturbationSpec()

    _source: Path | None = PrivateAttr(default=None)
    _index: dict | None = PrivateAttr(default=None)
    _added: dict[str, Span | None] = PrivateAttr(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _name_from_file(cls, data: Any, info: ValidationInfo) -> Any:
        path = (info.context or {}).get("path")
        if isinstance(data, dict) and not data.get("name") and path is not None:
            return {**data, "name": Path(path).stem}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> World:
        problems = [
            *self._name_problems(),
            *self._obstacle_problems(),
            *self._target_problems(),
            *self._object_problems(),
            *self._start_problems(),
            *self._perturbation_problems(),
        ]
        if problems:
            raise ValidationError.from_exception_data(
                "World", [_error(loc, message, ctx) for loc, message, ctx in problems]
            )
        return self

    # -- whole-world validation ------------------------------------------------------

    def _tables(self) -> list[tuple[str, dict[str, Any]]]:
        return [("obstacles", self.obstacles), ("targets", self.targets), ("objects", self.objects)]

    def _name_problems(self) -> list[tuple[Loc, str, dict]]:
        out: list[tuple[Loc, str, dict]] = []
        first: dict[str, str] = {}
        for table, entries in self._tables():
            for name in entries:
                if not NAME_PATTERN.fullmatch(name):
                    out.append(
                        (
                            (table, name),
                            f"{name!r} is not a valid name: use letters, digits and _, "
                            "not starting with a digit",
                            {},
                        )
                    )
                if name in first:
                    out.append(
                        (
                            (table, name),
                            f"the name {name!r} is used twice, by {first[name]}.{name} and "
                            f"{table}.{name}; targets, objects and obstacles share one "
                            "namespace",
                            {},
                        )
                    )
                else:
                    first[name] = table
        return out

    def _obstacle_problems(self) -> list[tuple[Loc, str, dict]]:
        out: list[tuple[Loc, str, dict]] = []
        b = self.bounds
        for name, ob in self.obstacles.items():
            x0, y0, x1, y1 = ob.footprint_bounds
            outside = (
                x1 <= b.x[0]
                or x0 >= b.x[1]
                or y1 <= b.y[0]
                or y0 >= b.y[1]
                or ob.z_max <= b.z[0]
                or ob.z_min >= b.z[1]
            )
            if outside:
                out.append(
                    (
                        ("obstacles", name),
                        f"obstacle {name!r} lies entirely outside the world's bounds "
                        f"({b.describe()})",
                        {},
                    )
                )
        return out

    def _floor_obstacle_at(self, xy: Any) -> str | None:
        """The first obstacle reaching the floor whose footprint holds ``xy``."""
        for name, ob in self.obstacles.items():
            if ob.z_min <= self.bounds.floor and bool(ob.contains_xy(np.asarray(xy, float))):
                return name
        return None

    def _obstacle_holding(self, point: Any) -> str | None:
        """The first obstacle whose interior holds the 3-D ``point``."""
        p = np.asarray(point, dtype=float)
        for name, ob in self.obstacles.items():
            if ob.z_min < p[2] < ob.z_max and bool(ob.contains_xy(p[:2])):
                return name
        return None

    def _obstacle_crossed(self, a: np.ndarray, b: np.ndarray) -> str | None:
        """The first obstacle whose interior the segment ab passes through."""
        for name, ob in self.obstacles.items():
            piece = _clip_to_slab(a, b, ob.z_min, ob.z_max)
            if piece is not None and polygon.segment_meets(ob.footprint, *piece):
                return name
        return None

    def _outside(self, *points: Any) -> bool:
        return not all(self.bounds.contains(p) for p in points)

    def _target_problems(self) -> list[tuple[Loc, str, dict]]:
        out: list[tuple[Loc, str, dict]] = []
        where = f"the world's bounds ({self.bounds.describe()})"
        for name, t in self.targets.items():
            if isinstance(t, PostureTarget):
                continue
            key = _geometry_key(t)
            loc: Loc = ("targets", name, key)
            label = f"target {name!r}"
            follows = getattr(t, "follows", None)
            if follows and follows not in self.objects:
                choices = ", ".join(self.objects) or "none: the world has no objects"
                out.append(
                    (
                        ("targets", name, "follows"),
                        f"{label} follows {follows!r}, which is not an object of this "
                        f"world; its objects: {choices}",
                        {},
                    )
                )
            if isinstance(t, BaseTarget):
                if self._outside(t.base):
                    out.append((loc, f"{label} ({t.describe()}) lies outside {where}", {}))
                elif hit := self._floor_obstacle_at(t.base):
                    out.append((loc, f"{label} ({t.describe()}) lies inside obstacle {hit!r}", {}))
                continue
            corners = t.bounds
            if isinstance(t, SphereTarget):
                corners = (t.centre, t.centre)
            if self._outside(*corners):
                out.append((loc, f"{label} ({t.describe()}) lies outside {where}", {}))
                continue
            if isinstance(t, LineTarget):
                hit = self._obstacle_crossed(t.start, t.end)
                if hit:
                    out.append(
                        (loc, f"{label} ({t.describe()}) passes through obstacle {hit!r}", {})
                    )
                continue
            inner = t.centre if isinstance(t, BoxTarget | SphereTarget) else t.point
            hit = self._obstacle_holding(inner)
            if hit:
                what = "lies" if isinstance(t, PointTarget) else "has its centre"
                out.append((loc, f"{label} ({t.describe()}) {what} inside obstacle {hit!r}", {}))
        return out

    def _perturbation_problems(self) -> list[tuple[Loc, str, dict]]:
        """An ``object_move`` names one of the world's objects and lands inside the bounds."""
        out: list[tuple[Loc, str, dict]] = []
        for k, event in enumerate(self.perturbations.events):
            if not isinstance(event, ObjectMove):
                continue
            loc: Loc = ("perturbations", "events", k)
            if event.object not in self.objects:
                names = ", ".join(self.objects) or "none"
                out.append(
                    (
                        (*loc, "object"),
                        f"object_move names {event.object!r}, but the world's objects are: {names}",
                        {},
                    )
                )
            x, y = event.position[:2]
            if not (
                self.bounds.x[0] <= x <= self.bounds.x[1]
                and self.bounds.y[0] <= y <= self.bounds.y[1]
            ):
                out.append(
                    (
                        (*loc, "position"),
                        f"object_move puts {event.object!r} outside the world's bounds "
                        f"({self.bounds.describe()})",
                        {},
                    )
                )
        return out

    def _object_problems(self) -> list[tuple[Loc, str, dict]]:
        out: list[tuple[Loc, str, dict]] = []
        for name, ob in self.objects.items():
            loc: Loc = ("objects", name, "at")
            top = ob.centre + np.array([0.0, 0.0, ob.vertical_extent / 2])
            if self._outside(ob.at, top):
                out.append(
                    (
                        loc,
                        f"object {name!r} lies outside the world's bounds "
                        f"({self.bounds.describe()})",
                        {},
                    )
                )
            elif hit := self._obstacle_holding(ob.centre):
                out.append((loc, f"object {name!r} lies inside obstacle {hit!r}", {}))
        return out

    def _start_problems(self) -> list[tuple[Loc, str, dict]]:
        out: list[tuple[Loc, str, dict]] = []
        s = self.start
        if self._outside(s.base):
            out.append(
                (
                    ("start", "base"),
                    f"the start ({s.base[0]:g}, {s.base[1]:g}) lies outside the world's "
                    f"bounds ({self.bounds.describe()})",
                    {},
                )
            )
        elif hit := self._floor_obstacle_at(s.base):
            out.append(
                (
                    ("start", "base"),
                    f"the start ({s.base[0]:g}, {s.base[1]:g}) lies inside obstacle {hit!r}",
                    {},
                )
            )
        if s.posture is not None:
            postures = [n for n, t in self.targets.items() if isinstance(t, PostureTarget)]
            if s.posture not in postures:
                known = "; the world defines none" if not postures else ""
                out.append(
                    (
                        ("start", "posture"),
                        f"the start posture {s.posture!r} is not a posture target of this "
                        f"world{known}",
                        {"expected": " or ".join(repr(p) for p in postures)},
                    )
                )
        return out

    # -- provenance ------------------------------------------------------------------

    @property
    def source(self) -> Path | None:
        """The file this world was loaded from, if any."""
        return self._source

    def with_source(self, path: Path) -> World:
        """Remember the file this world came from (for error positions); returns ``self``."""
        self._source = Path(path)
        self._index = None
        return self

    def span_of(self, *loc: str | int) -> Span | None:
        """Where in the source file the key ``loc`` was written (``None`` without a file)."""
        if len(loc) >= 2 and loc[0] == "targets" and loc[1] in self._added:
            return self._added[str(loc[1])]
        if self._source is None:
            return None
        from cbdsl.datafile import key_index, locate, read_data_text
        from cbdsl.errors import CbdslError

        if self._index is None:
            try:
                self._index = key_index(read_data_text(self._source, "world file"))
            except CbdslError:
                return None
        return locate(self._index, loc, str(self._source))

    def with_postures(self, postures: dict[str, tuple[PostureTarget, Span | None]]) -> World:
        """This world with a robot's named postures (its SRDF's) as targets.

        ``postures`` maps a name to the posture and where it is written. A name the
        world already uses (a target, obstacle or object) keeps the world's meaning:
        the world's own postures override the robot's. :meth:`span_of` places an added
        posture at its own file's line. Returns ``self`` when nothing is added.
        """
        taken = set(self.names)
        new = {n: pt for n, pt in postures.items() if n not in taken}
        if not new:
            return self
        out = self.model_copy(
            update={"targets": {**self.targets, **{n: t for n, (t, _) in new.items()}}}
        )
        out._source, out._index = self._source, self._index
        out._added = {**self._added, **{n: span for n, (_, span) in new.items()}}
        return out

    # -- lookups ---------------------------------------------------------------------

    @property
    def names(self) -> tuple[str, ...]:
        """Every name in the world: obstacles, targets and objects."""
        return (*self.obstacles, *self.targets, *self.objects)

    def target(self, name: str, span: Span | None = None) -> Target:
        """The target called ``name``; :class:`BindingError` listing the targets if none."""
        try:
            return self.targets[name]
        except KeyError:
            raise BindingError(
                f"world {self.name!r} has no target {name!r}",
                span=span,
                choices=tuple(self.targets),
            ) from None

    def base_target(self, name: str, span: Span | None = None) -> BaseTarget:
        """The base target called ``name`` (a position or pose for the base)."""
        return self._typed(name, span, (BaseTarget,), "a base target")

    def cartesian_target(self, name: str, span: Span | None = None) -> CartesianTarget:
        """The end-effector target called ``name`` (point, line, box or sphere)."""
        return self._typed(
            name,
            span,
            (PointTarget, LineTarget, BoxTarget, SphereTarget),
            "an end-effector target (point, line, box or sphere)",
        )

    def posture(self, name: str, span: Span | None = None) -> PostureTarget:
        """The posture target called ``name``."""
        return self._typed(name, span, (PostureTarget,), "a posture")

    def grasp_object(self, name: str, span: Span | None = None) -> GraspObject:
        """The object called ``name``."""
        try:
            return self.objects[name]
        except KeyError:
            raise BindingError(
                f"world {self.name!r} has no object {name!r}",
                span=span,
                choices=tuple(self.objects),
            ) from None

    def _typed(self, name: str, span: Span | None, types: tuple[type, ...], what: str) -> Any:
        t = self.target(name, span)
        if not isinstance(t, types):
            fitting = [n for n, v in self.targets.items() if isinstance(v, types)]
            raise BindingError(
                f"target {name!r} is a {t.kind} target, not {what}", span=span, choices=fitting
            )
        return t

    def base_obstacles(self, base_height: float) -> dict[str, Obstacle]:
        """The obstacles that stop a base of ``base_height`` [m] (see :func:`affects_base`)."""
        return {n: ob for n, ob in self.obstacles.items() if affects_base(ob, base_height)}


def _geometry_key(target: Any) -> str:
    for key in ("base", "point", "line", "box", "sphere", "joints_deg"):
        if key in type(target).model_fields:
            return key
    raise AssertionError(f"unknown target type {type(target).__name__}")


def _clip_to_slab(
    a: np.ndarray, b: np.ndarray, z_min: float, z_max: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of segment ab strictly between two heights, projected to x-y, or ``None``."""
    dz = b[2] - a[2]
    if dz == 0.0:
        return (a[:2], b[:2]) if z_min < a[2] < z_max else None
    t0, t1 = sorted(((z_min - a[2]) / dz, (z_max - a[2]) / dz))
    lo, hi = max(t0, 0.0), min(t1, 1.0)
    if lo >= hi:
        return None
    return (a + lo * (b - a))[:2], (a + hi * (b - a))[:2]


def _error(loc: Loc, message: str, ctx: dict[str, Any]) -> InitErrorDetails:
    if "expected" in ctx:
        # reported as a literal error so that the loader lists the valid choices
        kind = PydanticCustomError("literal_error", "{msg}", {"msg": message, **ctx})
    else:
        kind = PydanticCustomError("world", "{msg}", {"msg": message})
    return InitErrorDetails(type=kind, loc=loc, input=None)
