"""The robot description file format (``robots/NAME.toml``), as frozen pydantic models.

A robot file declares three things (``docs/robots.md`` has the full reference):

* ``[model]``: the kinematic model, a URDF path relative to the file (``urdf``) or a
  path inside example-robot-data's ``robots`` folder (``erd``); with ``[model.mount]``
  the URDF is an arm mounted on the base the file declares. ``[model.locked]`` holds
  uncontrolled joints at given positions, ``[[model.frames]]`` adds frames (``ee``).
* ``[base]``: the mobile base for the simulator (type, footprint, limits). The
  Pinocchio model then gets a planar root joint (x, y, θ).
* ``[resources.NAME]``: the named resources a policy binds (``Base``, ``Manip``,
  ``Gripper``, and subsets of the arm's joints), each with its sensor and actuator
  symbols, limits and C-space grid.

This module checks everything that can be checked without the URDF: types, bounds,
which keys each kind of resource takes, and cross-field counts (one grid dimension
per joint). Checks that need the kinematic model (unknown joints and frames) are in
:mod:`cbdsl.robot.builder`. All lengths are metres, angles radians, times seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from cbdsl.datafile import KeyPath, key_index, locate, model_from_text, read_keyed
from cbdsl.errors import RobotFileError
from cbdsl.fields.grid import MAX_DIMENSIONS
from cbdsl.geometry.polygon import polygon_problem, signed_area
from cbdsl.robot.erd import erd_dir
from cbdsl.robot.limits import (
    MAX_ARM_GRID_CELLS,
    MAX_BASE_GRID_CELLS,
    MAX_CELLS_PER_DIMENSION,
    MAX_LENGTH,
    MAX_VOXEL_CELLS,
    MAX_VOXEL_SIZE,
    MIN_VOXEL_SIZE,
    AngularAcceleration,
    AngularVelocity,
    JointValue,
    Length,
    LinearAcceleration,
    LinearVelocity,
    Mass,
    Offset,
)
from cbdsl.source import Span

__all__ = [
    "ARM",
    "BASE",
    "BaseSpec",
    "CANONICAL_KIND",
    "DEFAULT_SYMBOLS",
    "DescriptionFile",
    "FrameSpec",
    "GRIPPER",
    "GridCellsSpec",
    "LinkSpec",
    "ModelSpec",
    "MountSpec",
    "ResourceKind",
    "ResourceSpec",
    "RobotDescription",
    "VoxelsSpec",
    "inside",
    "load_description",
    "resolve_model_path",
    "resolve_srdf_path",
]

ResourceKind = Literal["base", "arm", "gripper"]
BASE: ResourceKind = "base"
ARM: ResourceKind = "arm"
GRIPPER: ResourceKind = "gripper"

#: The kind a resource has when its table does not say: by its (canonical) name.
CANONICAL_KIND: dict[str, ResourceKind] = {
    "Base": BASE,
    "Manip": ARM,
    "Manipulator": ARM,
    "Gripper": GRIPPER,
}

#: Sensor σ and actuator τ symbols of the thesis notation, by kind (section 4.3).
DEFAULT_SYMBOLS: dict[ResourceKind, tuple[str, str]] = {
    BASE: ("x", "X"),
    ARM: ("θ", "Θ"),
    GRIPPER: ("θg", "Θg"),
}

_NAME = r"^[A-Za-z][A-Za-z0-9_]*$"
Vec3 = tuple[Offset, Offset, Offset]
#: The most vertices of a footprint polygon.
MAX_FOOTPRINT_VERTICES = 1_000

_FROZEN = ConfigDict(frozen=True, extra="forbid")


class GridCellsSpec(BaseModel):
    """A resource's C-space grid: cells per dimension, and for an arm optionally its ranges.

    The base grid spans (x, y) and gets its ranges from the world's bounds, so a base
    grid gives ``cells`` only. An arm grid spans its joints in order; ``lower`` and
    ``upper`` ([rad] or [m]) default to the joint limits.
    """

    model_config = _FROZEN

    cells: tuple[Annotated[int, Field(ge=2, le=MAX_CELLS_PER_DIMENSION)], ...] = Field(
        min_length=1, max_length=MAX_DIMENSIONS
    )
    lower: tuple[JointValue, ...] | None = None
    upper: tuple[JointValue, ...] | None = None

    @model_validator(mode="after")
    def _ranges(self) -> GridCellsSpec:
        if (self.lower is None) != (self.upper is None):
            raise ValueError("give both lower and upper, or neither (the joint limits are used)")
        if self.lower is not None and self.upper is not None:
            n = len(self.cells)
            if len(self.lower) != n or len(self.upper) != n:
                raise ValueError(
                    f"cells, lower and upper need one entry per dimension; got "
                    f"{n}, {len(self.lower)} and {len(self.upper)}"
                )
            for d, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
                if not lo < hi:
                    raise ValueError(f"dimension {d}: lower ({lo:g}) must be below upper ({hi:g})")
        return self


class VoxelsSpec(BaseModel):
    """The arm's voxel map, in its base frame: ``cell_size`` [m], and optionally its box.

    ``lower`` and ``upper`` [m] are the box's corners (both or neither); without them
    the box is the one that holds every link point the arm's grid reaches (and
    ``cell_size`` is kept as given, 0.01 m by default).
    """

    model_config = _FROZEN

    cell_size: Annotated[float, Field(ge=MIN_VOXEL_SIZE, le=MAX_VOXEL_SIZE)] = 0.01
    lower: Vec3 | None = None
    upper: Vec3 | None = None

    @model_validator(mode="after")
    def _box(self) -> VoxelsSpec:
        if (self.lower is None) != (self.upper is None):
            raise ValueError("give both lower and upper, or neither (the arm's reach is used)")
        if self.lower is None or self.upper is None:
            return self
        for axis, lo, hi in zip("xyz", self.lower, self.upper, strict=True):
            if not lo < hi:
                raise ValueError(f"{axis}: lower ({lo:g}) must be below upper ({hi:g})")
        cells = self.cells
        if math.prod(cells) > MAX_VOXEL_CELLS:
            raise ValueError(
                f"the voxel map {' × '.join(map(str, cells))} has {math.prod(cells):,} voxels, "
                f"over the budget of {MAX_VOXEL_CELLS:,}; use larger cells or a smaller box"
            )
        return self

    @property
    def cells(self) -> tuple[int, int, int]:
        """Voxels per axis of the box (rounded up); only with ``lower`` and ``upper``."""
        assert self.lower is not None and self.upper is not None
        n = [
            max(2, math.ceil((hi - lo) / self.cell_size - 1e-9))
            for lo, hi in zip(self.lower, self.upper, strict=True)
        ]
        return n[0], n[1], n[2]


class LinkSpec(BaseModel):
    """One arm link for collision checks: a capsule from frame ``from`` to frame ``to``."""

    model_config = ConfigDict(frozen=True, extra="forbid", populate_by_name=True)

    from_: str = Field(alias="from", min_length=1)
    to: str = Field(min_length=1)
    radius: Length  # [m]


class FrameSpec(BaseModel):
    """An extra frame fixed to frame ``parent``: offset ``xyz`` [m] and URDF ``rpy`` [rad]."""

    model_config = _FROZEN

    name: str = Field(min_length=1)
    parent: str = Field(min_length=1)
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


class MountSpec(BaseModel):
    """Where an arm URDF's root sits on the declared base: a new frame named ``frame``.

    ``xyz`` [m] and URDF ``rpy`` [rad] are relative to the base frame (the ``Base``
    resource's ``frame``).
    """

    model_config = _FROZEN

    frame: str = Field(default="manip_base", min_length=1)
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


def resolve_model_path(spec: ModelSpec, robot_file: Path) -> Path | None:
    """The URDF file ``spec`` names: ``urdf`` relative to the robot file, ``erd`` in the data.

    Both stay inside their folder (:func:`inside`); ``None`` when example-robot-data
    is not installed.
    """
    if spec.urdf is not None:
        return inside(robot_file.resolve().parent, spec.urdf)
    root = erd_dir()
    return None if root is None or spec.erd is None else inside(root, spec.erd)


def resolve_srdf_path(spec: ModelSpec, robot_file: Path) -> Path | None:
    """The SRDF ``spec`` names: inside example-robot-data with ``erd``, else beside the file.

    ``None`` when there is none (or example-robot-data is not installed).
    """
    if spec.srdf is None:
        return None
    if spec.erd is not None:
        root = erd_dir()
        return None if root is None else inside(root, spec.srdf)
    return inside(robot_file.resolve().parent, spec.srdf)


def inside(folder: Path, relative: str) -> Path:
    """``folder / relative`` resolved, refusing a path that leaves ``folder``.

    Raises ``ValueError`` (which validation reports at the key) for an absolute
    path, and for one that ``..`` or a symbolic link takes out of the folder.
    """
    if Path(relative).is_absolute() or relative.startswith(("~", "\\")):
        raise ValueError(
            f"{relative!r} is an absolute path; give a path inside {folder} (relative to it)"
        )
    root = folder.resolve()
    target = (root / relative).resolve()
    if not target.is_relative_to(root):
        raise ValueError(f"{relative!r} leads out of {root}; the file must lie inside it")
    return target


class ModelSpec(BaseModel):
    """The kinematic model: exactly one of ``urdf`` and ``erd``, an optional mount."""

    model_config = _FROZEN

    urdf: str | None = Field(default=None, min_length=1)
    erd: str | None = Field(default=None, min_length=1)
    srdf: str | None = Field(default=None, min_length=1)
    mount: MountSpec | None = None
    locked: dict[str, JointValue] = Field(default_factory=dict)
    frames: tuple[FrameSpec, ...] = ()

    @field_validator("urdf")
    @classmethod
    def _urdf_exists(cls, value: str | None, info: ValidationInfo) -> str | None:
        path = (info.context or {}).get("path")
        if value is not None and isinstance(path, Path):
            target = inside(path.resolve().parent, value)
            if target.exists() and not target.is_file():
                raise ValueError(f"{target} is not a regular file; a URDF must be an ordinary file")
            if not target.is_file():
                raise ValueError(f"no such URDF file: {target}")
        return value

    @field_validator("erd")
    @classmethod
    def _erd_exists(cls, value: str | None) -> str | None:
        if value is None:
            return value
        root = erd_dir()
        if root is None:
            raise ValueError(
                "example-robot-data is not installed (no cmeel.prefix/share/example-robot-data"
                "/robots under site-packages)"
            )
        if not inside(root, value).is_file():
            raise ValueError(f"example-robot-data has no {value!r} (looked in {root})")
        return value

    @field_validator("srdf")
    @classmethod
    def _srdf_exists(cls, value: str | None, info: ValidationInfo) -> str | None:
        if value is None:
            return value
        if info.data.get("erd") is not None:
            root = erd_dir()
            if root is not None and not inside(root, value).is_file():
                raise ValueError(f"example-robot-data has no {value!r} (looked in {root})")
            return value
        path = (info.context or {}).get("path")
        if isinstance(path, Path):
            target = inside(path.resolve().parent, value)
            if not target.is_file():
                raise ValueError(f"no such SRDF file: {target}")
        return value

    @model_validator(mode="after")
    def _one_source(self) -> ModelSpec:
        if (self.urdf is None) == (self.erd is None):
            raise ValueError(
                "give exactly one kinematic model: urdf = 'file.urdf' (relative to this file) "
                "or erd = 'NAME_description/…' (example-robot-data)"
            )
        names = [f.name for f in self.frames]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"frames: {twice[0]!r} is declared twice")
        return self


class BaseSpec(BaseModel):
    """The mobile base, for the simulator: drive type, footprint, size, mass and limits.

    The footprint is a circle (``footprint_radius`` [m]) or a polygon (``footprint``,
    vertices (x, y) [m] in the base frame). Limits: linear velocity [m/s] and
    acceleration [m/s²], angular velocity [rad/s] and acceleration [rad/s²].
    """

    model_config = _FROZEN

    type: Literal["differential", "holonomic"]
    footprint_radius: Length | None = None
    footprint: (
        Annotated[tuple[tuple[Offset, Offset], ...], Field(max_length=MAX_FOOTPRINT_VERTICES)]
        | None
    ) = None
    width: Length | None = None
    height: Length
    wheel_base: Length | None = None
    mass: Mass
    max_linear_velocity: LinearVelocity
    max_linear_acceleration: LinearAcceleration
    max_angular_velocity: AngularVelocity
    max_angular_acceleration: AngularAcceleration
    lookahead: Length = 0.15
    """Distance [m] ahead of a differential base's axle of the point it steers
    (feedback linearisation); the controllers and the simulator use the same."""

    @field_validator("footprint")
    @classmethod
    def _polygon(
        cls, value: tuple[tuple[float, float], ...] | None
    ) -> tuple[tuple[float, float], ...] | None:
        if value is None:
            return value
        if len(value) < 3:
            raise ValueError(f"a footprint polygon needs at least 3 vertices, not {len(value)}")
        if abs(signed_area(value)) < 1e-12:
            raise ValueError("the footprint polygon has no area")
        problem = polygon_problem(value)
        if problem:
            raise ValueError(f"the footprint {problem.removeprefix('the ')}")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> BaseSpec:
        if (self.footprint_radius is None) == (self.footprint is None):
            raise ValueError("give exactly one of footprint_radius [m] and footprint (a polygon)")
        if self.type == "differential" and self.wheel_base is None:
            raise ValueError("a differential base needs wheel_base [m] (distance between wheels)")
        return self

    @property
    def swing_radius(self) -> float:
        """The radius [m] of the circle about the base origin that holds the footprint."""
        if self.footprint_radius is not None:
            return self.footprint_radius
        assert self.footprint is not None
        return max(math.hypot(x, y) for x, y in self.footprint)

    @property
    def footprint_polygon(self) -> tuple[tuple[float, float], ...] | None:
        """The polygon's vertices counter-clockwise, or ``None`` for a circular footprint."""
        if self.footprint is None:
            return None
        ccw = signed_area(self.footprint) > 0
        return self.footprint if ccw else tuple(reversed(self.footprint))


_KIND_FIELDS: dict[ResourceKind, frozenset[str]] = {
    BASE: frozenset({"frame", "grid"}),
    ARM: frozenset(
        {"joints", "ee", "base_frame", "neutral", "limits", "velocity", "grid", "links", "voxels"}
    ),
    GRIPPER: frozenset({"opening", "speed", "joint", "joint_positions"}),
}


class ResourceSpec(BaseModel):
    """One named resource. Which keys apply depends on ``kind``:

    * ``base``: ``frame`` (the base body frame, default ``base``), ``grid`` (cells only).
    * ``arm``: ``joints`` (URDF joint names, base to tip), ``ee`` (end-effector frame,
      default ``ee``), ``base_frame`` (the frame link positions are given in; default the
      first joint's parent link), ``neutral``, ``limits`` ([[lower, upper], …]) and
      ``velocity`` overriding the URDF, ``grid``, ``[[links]]`` (capsules), ``voxels``
      (the voxel map obstacles are seen in, :class:`VoxelsSpec`).
    * ``gripper``: ``opening`` ([closed, open] [m]; its neutral is open), ``speed`` [m/s];
      ``joint`` and ``joint_positions`` ([closed, open] in the joint's unit) when the
      opening drives a URDF joint (linearly).

    Every kind takes ``aliases`` and the notation's ``sensor``/``actuator`` symbols.
    ``kind`` defaults from the name (Base, Manip/Manipulator, Gripper).
    """

    model_config = _FROZEN

    kind: ResourceKind = Field(default=None, validate_default=True)
    aliases: tuple[Annotated[str, Field(pattern=_NAME)], ...] = ()
    sensor: str | None = Field(default=None, min_length=1)
    actuator: str | None = Field(default=None, min_length=1)
    frame: str | None = Field(default=None, min_length=1)
    joints: tuple[Annotated[str, Field(min_length=1)], ...] | None = None
    ee: str | None = Field(default=None, min_length=1)
    base_frame: str | None = Field(default=None, min_length=1)
    neutral: tuple[JointValue, ...] | None = None
    limits: tuple[tuple[JointValue, JointValue], ...] | None = None
    velocity: tuple[AngularVelocity, ...] | None = None
    grid: GridCellsSpec | None = None
    links: tuple[LinkSpec, ...] = ()
    voxels: VoxelsSpec | None = None
    opening: (
        tuple[Annotated[float, Field(le=MAX_LENGTH)], Annotated[float, Field(le=MAX_LENGTH)]] | None
    ) = None
    speed: LinearVelocity | None = None
    joint: str | None = Field(default=None, min_length=1)
    joint_positions: tuple[JointValue, JointValue] | None = None

    @field_validator("kind", mode="before")
    @classmethod
    def _kind_given(cls, value: Any) -> Any:
        if value is None:
            names = ", ".join(CANONICAL_KIND)
            raise ValueError(
                "only the resources named " + names + " have a kind by default; give kind = "
                "'arm' (a subset of Manip's joints), 'base' or 'gripper'"
            )
        return value

    @field_validator(
        "frame",
        "joints",
        "ee",
        "base_frame",
        "neutral",
        "limits",
        "velocity",
        "grid",
        "links",
        "voxels",
        "opening",
        "speed",
        "joint",
        "joint_positions",
    )
    @classmethod
    def _applies(cls, value: Any, info: ValidationInfo) -> Any:
        kind = info.data.get("kind")
        field = info.field_name
        if kind is None or field is None or field in _KIND_FIELDS[kind]:
            return value
        if field == "grid" and kind == GRIPPER:
            raise ValueError("the gripper has no C-space grid")
        allowed = ", ".join(sorted(_KIND_FIELDS[kind] | {"aliases", "sensor", "actuator"}))
        raise ValueError(f"a {kind} resource takes no {field!r} (it takes {allowed})")

    @field_validator("joints")
    @classmethod
    def _joints(cls, value: tuple[str, ...] | None) -> tuple[str, ...] | None:
        if value is not None:
            if not value:
                raise ValueError("an arm resource needs at least one joint")
            twice = [j for j in value if value.count(j) > 1]
            if twice:
                raise ValueError(f"joint {twice[0]!r} is listed twice")
        return value

    @field_validator("neutral", "limits", "velocity")
    @classmethod
    def _one_per_joint(cls, value: tuple[Any, ...] | None, info: ValidationInfo) -> Any:
        joints = info.data.get("joints")
        if value is None:
            return value
        if joints is not None and len(value) != len(joints):
            raise ValueError(
                f"{info.field_name} needs one entry per joint ({len(joints)}), not {len(value)}"
            )
        if info.field_name == "limits":
            for i, (lo, hi) in enumerate(value):
                if not lo < hi:
                    raise ValueError(f"joint {i + 1}: lower ({lo:g}) must be below upper ({hi:g})")
        return value

    @field_validator("grid")
    @classmethod
    def _grid_shape(cls, value: GridCellsSpec | None, info: ValidationInfo) -> Any:
        if value is None:
            return value
        if info.data.get("kind") == BASE:
            if value.lower is not None:
                raise ValueError(
                    "the base grid's ranges come from the world's bounds; give cells only"
                )
            if len(value.cells) != 2:
                raise ValueError(
                    f"the base grid spans (x, y): it needs 2 cell counts, not {len(value.cells)}"
                )
        cells = math.prod(value.cells)
        if info.data.get("kind") == BASE and cells > MAX_BASE_GRID_CELLS:
            raise ValueError(
                f"the base grid {' × '.join(map(str, value.cells))} has {cells:,} cells, over "
                f"the budget of {MAX_BASE_GRID_CELLS:,} cells (2048 × 2048) for a base grid"
            )
        if info.data.get("kind") == ARM and cells > MAX_ARM_GRID_CELLS:
            raise ValueError(
                f"the arm grid {' × '.join(map(str, value.cells))} has {cells:.3g} cells, over "
                f"the budget of {MAX_ARM_GRID_CELLS:,} cells for an arm grid (its lookup "
                "tables must fit in 2 GiB)"
            )
        joints = info.data.get("joints")
        if joints is not None and len(value.cells) != len(joints):
            raise ValueError(
                f"the grid needs one cell count per joint ({len(joints)}), not {len(value.cells)}"
            )
        return value

    @field_validator("opening", "joint_positions")
    @classmethod
    def _increasing(cls, value: tuple[float, float] | None, info: ValidationInfo) -> Any:
        if value is None:
            return value
        if info.field_name == "opening" and not 0.0 <= value[0] < value[1]:
            raise ValueError(
                f"opening is [closed, open] [m] with 0 ≤ closed < open, not [{value[0]:g}, "
                f"{value[1]:g}]"
            )
        if info.field_name == "joint_positions" and value[0] == value[1]:
            raise ValueError("joint_positions [closed, open] must differ")
        return value

    @model_validator(mode="after")
    def _required(self) -> ResourceSpec:
        if self.kind == ARM and self.joints is None:
            raise ValueError("an arm resource needs joints = ['…', …] (base to tip)")
        if self.kind == GRIPPER:
            if self.opening is None or self.speed is None:
                raise ValueError("a gripper needs opening = [closed, open] [m] and speed [m/s]")
            if (self.joint is None) != (self.joint_positions is None):
                raise ValueError("give joint and joint_positions together, or neither")
        return self

    @property
    def symbols(self) -> tuple[str, str]:
        """(sensor σ, actuator τ) symbols: as given, else the thesis notation's for the kind."""
        sensor, actuator = DEFAULT_SYMBOLS[self.kind]
        return (self.sensor or sensor, self.actuator or actuator)


class RobotDescription(BaseModel):
    """A whole robot file: its name, kinematic model, base and resources."""

    model_config = _FROZEN

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    title: str = ""
    model: ModelSpec
    base: BaseSpec | None = None
    resources: dict[Annotated[str, Field(pattern=_NAME)], ResourceSpec]

    @field_validator("resources", mode="before")
    @classmethod
    def _default_kinds(cls, value: Any) -> Any:
        if not isinstance(value, dict):
            return value
        out = {}
        for name, table in value.items():
            if isinstance(table, dict) and "kind" not in table and name in CANONICAL_KIND:
                table = {"kind": CANONICAL_KIND[name], **table}
            out[name] = table
        return out

    @field_validator("resources")
    @classmethod
    def _resources(cls, value: dict[str, ResourceSpec]) -> dict[str, ResourceSpec]:
        if not any(n in ("Manip", "Manipulator") and r.kind == ARM for n, r in value.items()):
            raise ValueError(
                "missing required resource Manip: add [resources.Manip] with the arm's joints"
            )
        for kind in (BASE, GRIPPER):
            named = [n for n, r in value.items() if r.kind == kind]
            if len(named) > 1:
                raise ValueError(f"only one {kind} resource is allowed, not {', '.join(named)}")
        seen: dict[str, str] = {}
        for name, spec in value.items():
            for alias in (name, *spec.aliases):
                if alias in seen and seen[alias] != name:
                    raise ValueError(f"the name {alias!r} is used by {seen[alias]} and {name}")
                seen[alias] = name
        return value

    @model_validator(mode="after")
    def _base_matches(self) -> RobotDescription:
        has_base_resource = any(r.kind == BASE for r in self.resources.values())
        if self.base is not None and not has_base_resource:
            raise ValueError("missing required resource Base: a robot with [base] needs one")
        if self.base is None and has_base_resource:
            raise ValueError("a Base resource needs a [base] table describing the mobile base")
        if self.model.mount is not None and self.base is None:
            raise ValueError("[model.mount] mounts an arm on a base; declare the [base] table")
        return self

    def resource_named(self, kind: ResourceKind) -> tuple[str, ResourceSpec] | None:
        """The (name, spec) of the main resource of ``kind`` (Manip for arms), if any."""
        if kind == ARM:
            for name in ("Manip", "Manipulator"):
                spec = self.resources.get(name)
                if spec is not None and spec.kind == ARM:
                    return name, spec
            return None
        for name, spec in self.resources.items():
            if spec.kind == kind:
                return name, spec
        return None


@dataclass(frozen=True)
class DescriptionFile:
    """A validated description with where it came from, to place later errors at their keys."""

    path: Path
    description: RobotDescription
    index: dict[KeyPath, tuple[int, int, int]]

    def span(self, *loc: str | int) -> Span | None:
        """The span of the key ``loc`` (or of its longest prefix written in the file)."""
        return locate(self.index, loc, str(self.path))

    def error(
        self,
        loc: KeyPath,
        message: str,
        *,
        choices: tuple[str, ...] = (),
        hint: str | None = None,
    ) -> RobotFileError:
        """A :class:`RobotFileError` at key ``loc``, its message prefixed with the dotted key."""
        where = ""
        for part in loc:
            where += f"[{part}]" if isinstance(part, int) else (f".{part}" if where else part)
        text = f"{where}: {message}" if where else message
        return RobotFileError(
            text, span=self.span(*loc), file=str(self.path), choices=choices, hint=hint
        )


def load_description(path: str | Path) -> DescriptionFile:
    """Read and validate a robot file; errors are :class:`RobotFileError` placed at their keys.

    A file already loaded with the same bytes is not validated again (the REPL asks
    on every input): the cache is keyed on the path (as given and resolved) and a hash
    of the bytes.
    """
    return _load_description(*read_keyed(path, "robot file"))


@lru_cache(maxsize=32)
def _load_description(file: str, where: str, digest: str, text: str) -> DescriptionFile:
    path = Path(file)
    description = model_from_text(text, file, RobotDescription, RobotFileError, {"path": path})
    return DescriptionFile(path=path, description=description, index=key_index(text))
