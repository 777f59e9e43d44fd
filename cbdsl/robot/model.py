"""``RobotModel``: one robot as the rest of cbdsl sees it.

A robot model is built from a description file by :mod:`cbdsl.robot.builder` (use
:func:`cbdsl.robot.builder.build_robot` or :func:`cbdsl.robot.catalog.load_robot`). It holds the
reduced Pinocchio model (uncontrolled joints locked), the control coordinates
(base pose, arm joints, gripper opening), the named resources a policy binds, the
base's physical description for the simulator, and the arm's link capsules.

Everything takes and returns control coordinates ``q`` (see
:mod:`cbdsl.robot.coordinates`). ``dofs`` arguments select Jacobian columns: a
resource name (``"Manip"``), several (``("Base", "Manip")``) or explicit indices.
One model reuses one Pinocchio ``Data``, so it is not thread-safe.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from cbdsl.errors import BindingError
from cbdsl.robot.chain import ArmChain
from cbdsl.robot.coordinates import CoordinateMap
from cbdsl.robot.description import BASE, GRIPPER, BaseSpec, RobotDescription
from cbdsl.robot.kinematics import FrameKinematics, Kinematics
from cbdsl.robot.resource import Resource
from cbdsl.robot.suggest import choices_for
from cbdsl.robot.urdf import frame_indices

__all__ = ["Dofs", "RobotModel"]

#: What selects Jacobian columns: resource name(s) or control-coordinate indices.
Dofs = str | Sequence[str] | Sequence[int] | np.ndarray | None


class RobotModel:
    """A robot's kinematics and resources in control coordinates (see the module docstring)."""

    def __init__(
        self,
        *,
        description: RobotDescription,
        path: Path,
        pinocchio_model: pin.Model,
        coords: CoordinateMap,
        before: np.ndarray,
        resources: Mapping[str, Resource],
        neutral: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        velocity: np.ndarray,
        chain: ArmChain,
        link_point_pairs: np.ndarray,
        locked: Mapping[str, float],
        renamed_frames: Mapping[str, str],
    ) -> None:
        self.description = description
        self.path = path
        self.pinocchio_model = pinocchio_model
        self.coords = coords
        self.kinematics = Kinematics(pinocchio_model, coords, before)
        self._resources = dict(resources)
        self._by_name = {alias: r for r in self._resources.values() for alias in r.names}
        self.neutral = neutral
        self.lower = lower
        self.upper = upper
        self.velocity = velocity
        self.chain = chain
        self.link_point_pairs = link_point_pairs
        self.locked = dict(locked)
        self.renamed_frames = dict(renamed_frames)
        self._frame_ids = frame_indices(pinocchio_model)
        manip = self.resource("Manip")
        self._link_frame_ids = np.array(
            [self._frame_ids[name] for name in chain.point_names], dtype=int
        )
        self._base_frame_id = self._frame_ids[manip.base_frame] if manip.base_frame else 0
        self._dofs_cache: dict[object, np.ndarray] = {}
        self._all_dofs = np.arange(self.nq, dtype=np.int64)

    # -- identity and resources ------------------------------------------------

    @property
    def name(self) -> str:
        return self.description.name

    @property
    def title(self) -> str:
        return self.description.title

    @property
    def base(self) -> BaseSpec | None:
        """The mobile base's description (type, footprint, limits), or ``None``."""
        return self.description.base

    @property
    def nq(self) -> int:
        """Number of control coordinates (degrees of freedom)."""
        return self.coords.n

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Names of the control coordinates: ``x``, ``y``, ``theta``, arm joints, ``opening``."""
        return self.coords.names

    @property
    def coordinate_units(self) -> tuple[str, ...]:
        """Each control coordinate's unit: ``"m"`` or ``"rad"``."""
        return self.coords.units

    @property
    def resources(self) -> tuple[Resource, ...]:
        """Every resource, in file order."""
        return tuple(self._resources.values())

    @property
    def resource_names(self) -> tuple[str, ...]:
        """Every name a policy may use for a resource (names and aliases)."""
        return tuple(self._by_name)

    def find_resource(self, name: str) -> Resource | None:
        """The resource called ``name`` (or with that alias), or ``None``."""
        return self._by_name.get(name)

    def resource(self, name: str) -> Resource:
        """The resource called ``name``; a :class:`~cbdsl.errors.BindingError` if none."""
        found = self._by_name.get(name)
        if found is None:
            raise BindingError(
                f"robot {self.name} has no resource {name!r}", choices=self.resource_names
            )
        return found

    @property
    def manip(self) -> Resource:
        return self.resource("Manip")

    @property
    def base_resource(self) -> Resource | None:
        return next((r for r in self._resources.values() if r.kind == BASE), None)

    @property
    def gripper(self) -> Resource | None:
        return next((r for r in self._resources.values() if r.kind == GRIPPER), None)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame of the Pinocchio model (links, joints, added frames)."""
        return tuple(self._frame_ids)

    def frame_id(self, name: str) -> int:
        """Pinocchio's index of frame ``name``; :class:`BindingError` with choices if none."""
        fid = self._frame_ids.get(name)
        if fid is None:
            raise BindingError(
                f"robot {self.name} has no frame {name!r}",
                choices=choices_for(name, self._frame_ids),
            )
        return fid

    def dofs(self, dofs: Dofs = None) -> np.ndarray:
        """Control indices for resource name(s) or indices; ``None`` means every coordinate."""
        if dofs is None:
            return self._all_dofs
        if isinstance(dofs, np.ndarray) and dofs.dtype == np.int64:
            return dofs  # checked when Kinematics first selects these columns
        key = dofs if isinstance(dofs, str) else tuple(np.asarray(dofs).tolist())
        hit = self._dofs_cache.get(key)
        if hit is not None:
            return hit
        if isinstance(dofs, str):
            out = np.array(self.resource(dofs).indices, dtype=np.int64)
        elif len(key) and all(isinstance(d, str) for d in key):
            out = np.array([i for d in key for i in self.resource(d).indices], dtype=np.int64)
        else:
            out = np.asarray(key, dtype=np.int64).reshape(-1)
            if out.size and (out.min() < 0 or out.max() >= self.nq):
                raise ValueError(f"control indices must lie in 0…{self.nq - 1}")
        self._dofs_cache[key] = out
        return out

    def configuration(
        self,
        base: Sequence[float] | np.ndarray | None = None,
        arm: Sequence[float] | np.ndarray | None = None,
        gripper: float | None = None,
    ) -> np.ndarray:
        """Control coordinates from parts; each missing part is taken from :attr:`neutral`."""
        q = self.neutral.copy()
        if base is not None:
            idx = self._part("Base", base, 3)
            q[idx] = base
        if arm is not None:
            idx = self._part("Manip", arm, self.manip.dof)
            q[idx] = arm
        if gripper is not None:
            g = self.gripper
            if g is None:
                raise BindingError(f"robot {self.name} has no gripper")
            q[g.indices[0]] = gripper
        return q

    def _part(self, name: str, values: Sequence[float] | np.ndarray, n: int) -> list[int]:
        r = self.find_resource(name)
        if r is None:
            raise BindingError(f"robot {self.name} has no {name} resource")
        if len(values) != n:
            raise ValueError(f"{name} takes {n} values, got {len(values)}")
        return list(r.indices)

    # -- kinematics --------------------------------------------------------------

    def _q(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.nq,):
            raise ValueError(
                f"{self.name} has {self.nq} control coordinates "
                f"({', '.join(self.coordinate_names)}), got shape {q.shape}"
            )
        return q

    def to_pinocchio(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Pinocchio's configuration vector (of :attr:`pinocchio_model`) for ``q``."""
        return self.coords.to_pinocchio(self._q(q))

    def from_pinocchio(self, q_pin: np.ndarray) -> np.ndarray:
        """Control coordinates of a Pinocchio configuration (a jointless gripper: neutral)."""
        g = self.gripper
        default = self.neutral[g.indices[0]] if g is not None else 0.0
        return self.coords.from_pinocchio(q_pin, gripper_default=float(default))

    def frame_pose(self, q: Sequence[float] | np.ndarray, frame: str = "ee"):
        """World position [m] (3,) and rotation matrix (3, 3) of ``frame`` at ``q``."""
        return self.kinematics.pose(self._q(q), self.frame_id(frame))

    def frame_position(self, q: Sequence[float] | np.ndarray, frame: str = "ee") -> np.ndarray:
        """World position [m] of ``frame`` at ``q``."""
        return self.frame_pose(q, frame)[0]

    def frame_kinematics(
        self, q: Sequence[float] | np.ndarray, frame: str = "ee", dofs: Dofs = None
    ) -> FrameKinematics:
        """Position, rotation and 6×n world-aligned Jacobian over ``dofs``, in one pass."""
        return self.kinematics.frame_kinematics(self._q(q), self.frame_id(frame), self.dofs(dofs))

    def jacobian(
        self, q: Sequence[float] | np.ndarray, frame: str = "ee", dofs: Dofs = None
    ) -> np.ndarray:
        """The frame's 6×n world-aligned Jacobian (linear rows, then angular) over ``dofs``."""
        return self.kinematics.jacobian(self._q(q), self.frame_id(frame), self.dofs(dofs))

    def manipulability(
        self, q: Sequence[float] | np.ndarray, frame: str = "ee", dofs: Dofs = "Manip"
    ) -> float:
        """Yoshikawa's w = √det(J Jᵀ) of the frame's translational Jacobian over ``dofs``."""
        return self.kinematics.manipulability(self._q(q), self.frame_id(frame), self.dofs(dofs))

    def manipulability_gradient(
        self, q: Sequence[float] | np.ndarray, frame: str = "ee", dofs: Dofs = "Manip"
    ) -> tuple[float, np.ndarray]:
        """(w, ∂w/∂q over ``dofs``), analytic (see :mod:`cbdsl.robot.kinematics`)."""
        return self.kinematics.manipulability_gradient(
            self._q(q), self.frame_id(frame), self.dofs(dofs)
        )

    # -- link geometry -----------------------------------------------------------

    @property
    def link_radii(self) -> np.ndarray:
        """Radius [m] of each arm link capsule, in the file's order."""
        return np.array([link.radius for link in self.manip.links])

    def link_segments(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """World positions [m] of each arm link's end points: (n_links, 2, 3)."""
        q_pin = self.to_pinocchio(q)
        model, data = self.kinematics.model, self.kinematics.data
        pin.forwardKinematics(model, data, q_pin)
        points = np.empty((len(self._link_frame_ids), 3))
        for m, fid in enumerate(self._link_frame_ids):
            points[m] = pin.updateFramePlacement(model, data, int(fid)).translation
        return points[self.link_point_pairs]

    def link_points_batch(self, Q_arm: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Link end points [m] in the arm's base frame for many arm configurations.

        ``Q_arm`` is (N, n_arm_joints) in the Manip resource's order; the result is
        (N, n_points, 3), point ``m`` being frame ``chain.point_names[m]``.
        :attr:`link_point_pairs` (n_links, 2) indexes the points of each link.
        """
        return self.chain.points(Q_arm, out=out)

    def arm_base_pose(self, q: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position [m] and rotation of the arm's base frame (the batch points' frame)."""
        return self.kinematics.pose(self._q(q), self._base_frame_id)

    def __repr__(self) -> str:
        kinds = ", ".join(r.name for r in self.resources)
        return f"RobotModel({self.name!r}, nq={self.nq}, resources=[{kinds}])"
