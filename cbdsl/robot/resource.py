"""A robot resource: a named subset of the control coordinates that a controller binds.

The policy language writes ``H^<Base>φ`` or ``M^<Base,Manip>φ``; binding looks the
names up here. A :class:`Resource` knows its coordinate indices into the robot's
control vector ``q``, the URDF joints and frames behind them, the thesis notation's
sensor σ and actuator τ symbols, its limits, and (for the base and arm kinds) the
cell counts of its configuration-space grid.

The base grid spans (x, y) only (the thesis treats the base as holonomic for
planning) and its ranges are the world's bounds, so :meth:`Resource.grid_spec` takes
them; an arm grid spans its joints over their limits (or the file's ranges).
"""

from __future__ import annotations

from collections.abc import Sequence

from pydantic import BaseModel, ConfigDict, Field

from cbdsl.errors import BindingError
from cbdsl.fields.grid import GridSpec
from cbdsl.robot.description import ARM, BASE, GRIPPER, ResourceKind, VoxelsSpec

__all__ = ["LinkSegment", "Resource"]

_FROZEN = ConfigDict(frozen=True, extra="forbid")


class LinkSegment(BaseModel):
    """An arm link as a capsule: the segment between two frames, and its radius [m]."""

    model_config = _FROZEN

    start: str
    end: str
    radius: float = Field(gt=0)


class Resource(BaseModel):
    """One named resource of a robot (see the module docstring).

    ``indices`` index the control vector ``q`` and ``coordinates`` name them;
    ``lower``/``upper`` are position limits and ``velocity`` speed limits per
    coordinate, in the coordinate's unit ([m], [rad], [m/s], [rad/s]; the base's x, y
    and θ are unbounded).
    """

    model_config = _FROZEN

    name: str
    aliases: tuple[str, ...] = ()
    kind: ResourceKind
    indices: tuple[int, ...]
    coordinates: tuple[str, ...]
    joints: tuple[str, ...] = ()
    frames: tuple[str, ...] = ()
    sensor: str
    actuator: str
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]
    ee: str | None = None
    base_frame: str | None = None
    grid_cells: tuple[int, ...] | None = None
    grid_lower: tuple[float, ...] | None = None
    grid_upper: tuple[float, ...] | None = None
    grid_indices: tuple[int, ...] = ()
    links: tuple[LinkSegment, ...] = ()
    voxels: VoxelsSpec | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """The name and its aliases, as a policy may write them."""
        return (self.name, *self.aliases)

    @property
    def dof(self) -> int:
        """Number of control coordinates."""
        return len(self.indices)

    @property
    def has_grid(self) -> bool:
        """Whether a harmonic controller can bind this resource (it has a C-space grid)."""
        return self.grid_cells is not None

    def grid_spec(
        self,
        world_lower: Sequence[float] | None = None,
        world_upper: Sequence[float] | None = None,
    ) -> GridSpec:
        """The resource's C-space grid.

        A base grid spans (x, y) over the world's bounds, ``world_lower`` = (x_min,
        y_min) and ``world_upper`` = (x_max, y_max) [m]; an arm grid spans its joints
        and ignores them. Raises :class:`~cbdsl.errors.BindingError` when the resource
        has no grid (the gripper never has one).
        """
        if self.grid_cells is None:
            what = "the gripper" if self.kind == GRIPPER else f"resource {self.name}"
            raise BindingError(f"{what} has no C-space grid")
        if self.kind == BASE:
            if world_lower is None or world_upper is None:
                raise ValueError("a base grid's ranges are the world's bounds; pass them")
            lower = tuple(float(v) for v in world_lower)
            upper = tuple(float(v) for v in world_upper)
        else:
            assert self.kind == ARM and self.grid_lower is not None and self.grid_upper is not None
            lower, upper = self.grid_lower, self.grid_upper
        return GridSpec(cells=self.grid_cells, lower=lower, upper=upper)
