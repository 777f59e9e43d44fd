"""From a validated robot file to a :class:`~cbdsl.robot.model.RobotModel`.

The steps, each reporting a :class:`~cbdsl.errors.RobotFileError` at the key that
caused it (with the valid names, or the closest few, as choices):

1. load the URDF (``urdf`` or ``erd``) with a planar root joint when the file has a
   ``[base]``, or mount an arm URDF on the declared base (``[model.mount]``);
2. add the file's extra frames (``[[model.frames]]``, e.g. ``ee``);
3. lock every joint no resource controls (wheels, head, hand, a torso) at its
   ``[model.locked]`` position (default 0, clipped into its limits) by building
   Pinocchio's reduced model;
4. lay out the control coordinates (base, Manip joints in chain order, gripper) and
   the resources, with limits from the URDF unless the file overrides them;
5. extract the arm's serial chain for batch link kinematics.

Pinocchio exceptions never escape: :mod:`cbdsl.robot.urdf` turns URDF failures into
:class:`~cbdsl.robot.urdf.UrdfError`, and every name is checked before Pinocchio
sees it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from cbdsl.datafile import KeyPath, read_data_text
from cbdsl.errors import CbdslIOError
from cbdsl.robot.chain import ArmChain
from cbdsl.robot.coordinates import CoordinateMap
from cbdsl.robot.description import (
    ARM,
    BASE,
    GRIPPER,
    DescriptionFile,
    ResourceSpec,
    load_description,
    resolve_model_path,
)
from cbdsl.robot.erd import erd_dir
from cbdsl.robot.model import RobotModel
from cbdsl.robot.resource import LinkSegment, Resource
from cbdsl.robot.suggest import choices_for
from cbdsl.robot.urdf import (
    ROOT_JOINT,
    UrdfError,
    frame_indices,
    load_urdf,
    mount_arm,
    placement,
)
from cbdsl.robot.urdf_tree import check_meshes, check_tree, read_tree

__all__ = ["PRISMATIC_JOINTS", "REVOLUTE_JOINTS", "build_robot"]

#: Pinocchio joint types a resource can control (one coordinate each, with limits).
REVOLUTE_JOINTS = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
PRISMATIC_JOINTS = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)

_BASE_COORDINATES = ("x", "y", "theta")
_OPENING = "opening"


def build_robot(path: str | Path) -> RobotModel:
    """Load, validate and build the robot described by the TOML file at ``path``."""
    return _Builder(load_description(path)).build()


class _Builder:
    """One build: the file, and the Pinocchio models as the steps produce them."""

    def __init__(self, dfile: DescriptionFile) -> None:
        self.file = dfile
        self.desc = dfile.description
        manip = self.desc.resource_named(ARM)
        assert manip is not None  # the description guarantees it
        self.manip_name, self.manip = manip
        self.base_entry = self.desc.resource_named(BASE)
        self.gripper_entry = self.desc.resource_named(GRIPPER)

    # -- 1. loading --------------------------------------------------------------

    def _source_key(self) -> KeyPath:
        return ("model", "urdf") if self.desc.model.urdf is not None else ("model", "erd")

    @property
    def base_frame(self) -> str:
        if self.base_entry is None:
            return "base"
        return self.base_entry[1].frame or "base"

    def _folders(self) -> tuple[Path, Path]:
        """The robot's data folder (meshes must lie inside) and where ``package://`` points."""
        if self.desc.model.urdf is not None:
            folder = self.file.path.resolve().parent
            return folder, folder
        root = erd_dir()
        assert root is not None  # resolve_model_path found the file in it
        return root.parent, root.parent.parent

    def _read_urdf(self, urdf: Path) -> str:
        """The URDF's text, its tree and mesh paths checked (errors at its lines)."""
        try:
            text = read_data_text(urdf, "URDF file")
        except CbdslIOError as exc:  # a FIFO, a huge or binary file: at the key naming it
            raise self.file.error(self._source_key(), exc.diagnostics[0].message) from None
        tree = read_tree(text, str(urdf))
        check_tree(tree)
        check_meshes(tree, urdf, *self._folders())
        return text

    def _load(self) -> tuple[pin.Model, dict[str, str]]:
        try:
            urdf = resolve_model_path(self.desc.model, self.file.path)
        except ValueError as exc:
            raise self.file.error(self._source_key(), str(exc)) from None
        if urdf is None:
            raise self.file.error(self._source_key(), "example-robot-data is not installed")
        text = self._read_urdf(urdf)
        mount = self.desc.model.mount
        try:
            if mount is not None:
                arm = load_urdf(urdf, planar_root=False, text=text)
                where = placement(mount.xyz, mount.rpy)
                return mount_arm(arm, self.base_frame, mount.frame, where)
            return load_urdf(urdf, planar_root=self.desc.base is not None, text=text), {}
        except UrdfError as exc:
            raise self.file.error(self._source_key(), str(exc)) from None

    def _frame(self, model: pin.Model, name: str, loc: KeyPath, what: str = "frame") -> int:
        index = frame_indices(model)
        if name not in index:
            raise self.file.error(
                loc,
                f"unknown {what} {name!r} in the kinematic model",
                choices=choices_for(name, index),
            )
        return index[name]

    # -- 2. extra frames ---------------------------------------------------------

    def _add_frames(self, model: pin.Model) -> None:
        for i, spec in enumerate(self.desc.model.frames):
            if spec.name in frame_indices(model):
                raise self.file.error(
                    ("model", "frames", i, "name"), f"the model already has a frame {spec.name!r}"
                )
            parent_id = self._frame(model, spec.parent, ("model", "frames", i, "parent"))
            parent = model.frames[parent_id]
            where = parent.placement * placement(spec.xyz, spec.rpy)
            model.addFrame(
                pin.Frame(spec.name, parent.parentJoint, parent_id, where, pin.FrameType.OP_FRAME),
                False,
            )

    # -- 3. locking --------------------------------------------------------------

    def _movable(self, model: pin.Model) -> list[str]:
        return [
            str(model.names[j]) for j in range(1, model.njoints) if model.names[j] != ROOT_JOINT
        ]

    def _controlled(self, model: pin.Model) -> dict[str, KeyPath]:
        """Joints some resource controls, each with the key that names it."""
        movable = self._movable(model)
        out: dict[str, KeyPath] = {}
        kinds: dict[str, str] = {}
        for rname, spec in self.desc.resources.items():
            names: Sequence[str] = spec.joints or ()
            key: KeyPath = ("resources", rname, "joints")
            if spec.kind == GRIPPER and spec.joint is not None:
                names, key = (spec.joint,), ("resources", rname, "joint")
            for joint in names:
                if joint not in movable:
                    raise self.file.error(
                        key,
                        f"unknown joint {joint!r}",
                        choices=choices_for(joint, movable),
                    )
                jm = model.joints[model.getJointId(joint)]
                kind = jm.shortname()
                if kind not in REVOLUTE_JOINTS | PRISMATIC_JOINTS:
                    raise self.file.error(
                        key,
                        f"joint {joint!r} is a {kind}; a resource can control only revolute "
                        "and prismatic joints with limits",
                    )
                if kinds.setdefault(joint, spec.kind) != spec.kind:
                    raise self.file.error(
                        key,
                        f"joint {joint!r} is an arm joint; the gripper needs a joint of its own",
                    )
                out.setdefault(joint, key)
        return out

    def _lock(self, model: pin.Model, controlled: dict[str, KeyPath]) -> tuple[pin.Model, dict]:
        movable = self._movable(model)
        q_ref = pin.neutral(model)
        lower, upper = model.lowerPositionLimit, model.upperPositionLimit
        for name in movable:
            jm = model.joints[model.getJointId(name)]
            if jm.nq == 1 and lower[jm.idx_q] <= upper[jm.idx_q]:
                q_ref[jm.idx_q] = min(max(0.0, lower[jm.idx_q]), upper[jm.idx_q])
        locked: dict[str, float] = {}
        for name, value in self.desc.model.locked.items():
            key: KeyPath = ("model", "locked", name)
            if name not in movable:
                raise self.file.error(
                    key, f"unknown joint {name!r}", choices=choices_for(name, movable)
                )
            if name in controlled:
                raise self.file.error(
                    key, f"joint {name!r} is controlled by a resource; it cannot be locked"
                )
            jm = model.joints[model.getJointId(name)]
            if jm.nq == 1:
                lo, hi = lower[jm.idx_q], upper[jm.idx_q]
                if not lo <= value <= hi:
                    raise self.file.error(
                        key, f"{value:g} lies outside the joint's limits [{lo:g}, {hi:g}]"
                    )
                q_ref[jm.idx_q] = value
            elif jm.nq == 2 and jm.nv == 1:  # continuous: (cos, sin)
                q_ref[jm.idx_q] = math.cos(value)
                q_ref[jm.idx_q + 1] = math.sin(value)
            else:
                raise self.file.error(
                    key, f"joint {name!r} ({jm.shortname()}) cannot be locked at a number"
                )
            locked[name] = float(value)
        to_lock = [model.getJointId(n) for n in movable if n not in controlled]
        for name in movable:
            if name not in controlled and name not in locked:
                jm = model.joints[model.getJointId(name)]
                if jm.nq == 1:
                    locked[name] = float(q_ref[jm.idx_q])
                elif jm.nq == 2 and jm.nv == 1:
                    locked[name] = math.atan2(q_ref[jm.idx_q + 1], q_ref[jm.idx_q])
        if not to_lock:
            return model, locked
        return pin.buildReducedModel(model, to_lock, q_ref), locked

    # -- 4. coordinates and resources ----------------------------------------------

    def _joint_limits(
        self, model: pin.Model, spec: ResourceSpec, rname: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        assert spec.joints is not None
        ids = [model.getJointId(j) for j in spec.joints]
        qi = [model.joints[i].idx_q for i in ids]
        vi = [model.joints[i].idx_v for i in ids]
        lower = model.lowerPositionLimit[qi].copy()
        upper = model.upperPositionLimit[qi].copy()
        velocity = model.velocityLimit[vi].copy()
        if spec.limits is not None:
            lower = np.array([lo for lo, _ in spec.limits])
            upper = np.array([hi for _, hi in spec.limits])
        else:
            for j, lo, hi in zip(spec.joints, lower, upper, strict=True):
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi and hi - lo < 1e6):
                    raise self.file.error(
                        ("resources", rname, "joints"),
                        f"joint {j!r} has no usable limits in the URDF (lower {lo:g}, upper "
                        f"{hi:g}); give limits = [[lower, upper], …]",
                    )
        if spec.velocity is not None:
            velocity = np.array(spec.velocity)
        else:
            for j, v in zip(spec.joints, velocity, strict=True):
                if not (math.isfinite(v) and v > 0):
                    raise self.file.error(
                        ("resources", rname, "joints"),
                        f"joint {j!r} has no velocity limit in the URDF; give velocity = […]",
                    )
        return lower, upper, velocity

    def _check_chain_order(self, model: pin.Model) -> list[int]:
        assert self.manip.joints is not None
        ids = [int(model.getJointId(j)) for j in self.manip.joints]
        key = ("resources", self.manip_name, "joints")
        for prev, cur, prev_name, cur_name in zip(
            ids, ids[1:], self.manip.joints, self.manip.joints[1:], strict=False
        ):
            if prev not in list(model.supports[cur]):
                raise self.file.error(
                    key,
                    f"joints must be listed base to tip along one chain: {prev_name!r} does not "
                    f"come before {cur_name!r}",
                )
            parent = int(model.parents[cur])
            if parent != prev:
                raise self.file.error(
                    key,
                    f"joint {model.names[parent]!r} lies between {prev_name!r} and {cur_name!r}; "
                    "add it to the arm's joints or lock it",
                )
        return ids

    def _check_base_frame(self, model: pin.Model) -> None:
        if self.base_entry is None:
            return
        key = ("resources", self.base_entry[0], "frame")
        fid = self._frame(model, self.base_frame, key)
        if model.names[model.frames[fid].parentJoint] != ROOT_JOINT:
            raise self.file.error(
                key, f"frame {self.base_frame!r} does not move with the base's planar root joint"
            )

    def _lay_out_base(self, model: pin.Model, layout: _Layout) -> None:
        if self.desc.base is None:
            return
        root = int(model.getJointId(ROOT_JOINT))
        layout.base_q, layout.base_v = model.joints[root].idx_q, model.joints[root].idx_v
        b = self.desc.base
        speeds = (b.max_linear_velocity, b.max_linear_velocity, b.max_angular_velocity)
        for k, (name, unit, speed) in enumerate(
            zip(_BASE_COORDINATES, ("m", "m", "rad"), speeds, strict=True)
        ):
            layout.add(name, unit, -math.inf, math.inf, speed, 0.0, (root, k))

    def _lay_out_arm(
        self, model: pin.Model, arm_ids: list[int], layout: _Layout
    ) -> tuple[int, ...]:
        """Add the Manip joints; returns their control indices."""
        assert self.manip.joints is not None
        lower, upper, velocity = self._joint_limits(model, self.manip, self.manip_name)
        neutral = (
            np.array(self.manip.neutral) if self.manip.neutral is not None else (lower + upper) / 2
        )
        start = layout.n
        for j, jid in enumerate(arm_ids):
            name = self.manip.joints[j]
            if not lower[j] <= neutral[j] <= upper[j]:
                raise self.file.error(
                    ("resources", self.manip_name, "neutral"),
                    f"joint {name!r}: neutral {neutral[j]:g} lies outside "
                    f"[{lower[j]:g}, {upper[j]:g}]",
                )
            jm = model.joints[jid]
            unit = "m" if jm.shortname() in PRISMATIC_JOINTS else "rad"
            layout.add(
                name, unit, lower[j], upper[j], velocity[j], neutral[j], (jid, 0),
                joint=(jm.idx_q, jm.idx_v, 1.0, 0.0),
            )  # fmt: skip
        return tuple(range(start, layout.n))

    def _lay_out_gripper(self, model: pin.Model, layout: _Layout) -> None:
        if self.gripper_entry is None:
            return
        gname, g = self.gripper_entry
        assert g.opening is not None and g.speed is not None
        closed, opened = g.opening
        owner, joint = (-1, 0), None
        if g.joint is not None and g.joint_positions is not None:
            jid = int(model.getJointId(g.joint))
            jm = model.joints[jid]
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            for p in g.joint_positions:
                if not lo <= p <= hi:
                    raise self.file.error(
                        ("resources", gname, "joint_positions"),
                        f"{p:g} lies outside joint {g.joint!r}'s limits [{lo:g}, {hi:g}]",
                    )
            k = (g.joint_positions[1] - g.joint_positions[0]) / (opened - closed)
            owner, joint = (jid, 0), (jm.idx_q, jm.idx_v, k, g.joint_positions[0] - closed * k)
        layout.add(_OPENING, "m", closed, opened, g.speed, opened, owner, joint=joint)

    def _check_srdf(self, model: pin.Model, renamed: dict[str, str]) -> None:
        """The SRDF's group states name the URDF's joints, its pairs its links (at its lines)."""
        from cbdsl.robot.srdf import robot_srdf

        try:
            srdf = robot_srdf(self.file)
        except ValueError as exc:
            raise self.file.error(("model", "srdf"), str(exc)) from None
        except CbdslIOError as exc:
            raise self.file.error(("model", "srdf"), exc.diagnostics[0].message) from None
        if srdf is None:
            return
        joints = set(model.names)
        frames = {f.name for f in model.frames} | set(renamed)
        for state in srdf.group_states.values():
            for joint in state.values:
                if joint not in joints:
                    raise srdf.error(
                        f"group state {state.name!r}: the URDF has no joint {joint!r}",
                        state.line,
                        state.column,
                    )
        for pair in srdf.disabled_collisions:
            for link in (pair.link1, pair.link2):
                if link not in frames:
                    raise srdf.error(
                        f"<disable_collisions>: the URDF has no link {link!r}",
                        pair.line,
                        pair.column,
                    )

    def build(self) -> RobotModel:
        full, renamed = self._load()
        self._add_frames(full)
        self._check_srdf(full, renamed)
        self._check_base_frame(full)
        model, locked = self._lock(full, self._controlled(full))
        arm_ids = self._check_chain_order(model)
        layout = _Layout()
        self._lay_out_base(model, layout)
        arm_idx = self._lay_out_arm(model, arm_ids, layout)
        self._lay_out_gripper(model, layout)
        manip_base_frame = self._arm_base_frame(model)
        chain, pairs = self._chain(model, arm_ids, manip_base_frame)
        resources = {
            rname: self._resource(model, rname, spec, layout, arm_idx, manip_base_frame, chain)
            for rname, spec in self.desc.resources.items()
        }
        return RobotModel(
            description=self.desc,
            path=self.file.path,
            pinocchio_model=model,
            coords=layout.coordinate_map(model),
            before=_ancestry(model, layout.owner),
            resources=resources,
            neutral=np.array(layout.neutral),
            lower=np.array(layout.lower),
            upper=np.array(layout.upper),
            velocity=np.array(layout.velocity),
            chain=chain,
            link_point_pairs=pairs,
            locked=locked,
            renamed_frames=renamed,
        )

    def _check_cell_width(
        self,
        rname: str,
        cells: Sequence[int],
        lower: Sequence[float],
        upper: Sequence[float],
        idx: Sequence[int],
        layout: _Layout,
    ) -> None:
        """An arm grid's cells of a revolute joint are at most 180° wide (at the grid key)."""
        for n, lo, hi, i in zip(cells, lower, upper, idx, strict=True):
            if layout.units[i] == "rad" and (hi - lo) / n > math.pi:
                raise self.file.error(
                    ("resources", rname, "grid"),
                    f"the cells of joint {layout.names[i]!r} are "
                    f"{math.degrees((hi - lo) / n):.0f}° wide, over 180°; give it more cells",
                )

    def _arm_base_frame(self, model: pin.Model) -> str:
        key = ("resources", self.manip_name, "base_frame")
        if self.manip.base_frame is not None:
            self._frame(model, self.manip.base_frame, key)
            return self.manip.base_frame
        assert self.manip.joints is not None
        first = self.manip.joints[0]
        for f in model.frames:
            if f.name == first and f.type == pin.FrameType.JOINT:
                return str(model.frames[f.parentFrame].name)
        raise self.file.error(key, "cannot tell which frame the arm is mounted on; give base_frame")

    def _chain(
        self, model: pin.Model, ids: list[int], base_frame: str
    ) -> tuple[ArmChain, np.ndarray]:
        """The serial chain from the arm's base frame, and each link's pair of point indices."""
        rname = self.manip_name
        base_id = self._frame(model, base_frame, ("resources", rname, "base_frame"))
        mount_joint = int(model.parents[ids[0]])
        base = model.frames[base_id]
        if base.parentJoint != mount_joint:
            raise self.file.error(
                ("resources", rname, "base_frame"),
                f"frame {base_frame!r} must be fixed to the link joint "
                f"{model.names[ids[0]]!r} is mounted on",
            )
        base_inv = base.placement.inverse()
        rotation, translation, axis, prismatic = [], [], [], []
        for k, jid in enumerate(ids):
            where = base_inv * model.jointPlacements[jid] if k == 0 else model.jointPlacements[jid]
            rotation.append(where.rotation.copy())
            translation.append(where.translation.copy())
            jm = model.joints[jid]
            jd = jm.createData()
            jm.calc(jd, np.zeros(model.nq))
            S = np.array(jd.S).reshape(6)
            is_prismatic = jm.shortname() in PRISMATIC_JOINTS
            a = S[:3] if is_prismatic else S[3:]
            axis.append(a / np.linalg.norm(a))
            prismatic.append(is_prismatic)
        point_names: list[str] = []
        point_joint: list[int] = []
        point_offset: list[np.ndarray] = []
        pairs: list[tuple[int, int]] = []
        for i, link in enumerate(self.manip.links):
            pair = []
            for end, frame_name in (("from", link.from_), ("to", link.to)):
                key = ("resources", rname, "links", i, end)
                fid = self._frame(model, frame_name, key)
                if frame_name not in point_names:
                    f = model.frames[fid]
                    if f.parentJoint == mount_joint:
                        point_joint.append(-1)
                        point_offset.append((base_inv * f.placement).translation.copy())
                    elif f.parentJoint in ids:
                        point_joint.append(ids.index(f.parentJoint))
                        point_offset.append(f.placement.translation.copy())
                    else:
                        raise self.file.error(
                            key,
                            f"frame {frame_name!r} does not move with the arm's joints only "
                            f"(it hangs on joint {model.names[f.parentJoint]!r})",
                        )
                    point_names.append(frame_name)
                pair.append(point_names.index(frame_name))
            pairs.append((pair[0], pair[1]))
        chain = ArmChain(
            joints=tuple(self.manip.joints or ()),
            rotation=np.ascontiguousarray(np.array(rotation).reshape(-1, 3, 3)),
            translation=np.ascontiguousarray(np.array(translation).reshape(-1, 3)),
            axis=np.ascontiguousarray(np.array(axis).reshape(-1, 3)),
            prismatic=np.array(prismatic, dtype=np.bool_),
            point_names=tuple(point_names),
            point_joint=np.array(point_joint, dtype=np.int64),
            point_offset=np.ascontiguousarray(np.array(point_offset).reshape(-1, 3)),
        )
        return chain, np.array(pairs, dtype=int).reshape(-1, 2)

    def _resource(
        self,
        model: pin.Model,
        rname: str,
        spec: ResourceSpec,
        layout: _Layout,
        arm_idx: tuple[int, ...],
        manip_base_frame: str,
        chain: ArmChain,
    ) -> Resource:
        names, lower, upper, velocity = layout.names, layout.lower, layout.upper, layout.velocity
        sensor, actuator = spec.symbols
        aliases = spec.aliases
        if rname == "Manip" and "Manipulator" not in aliases:
            aliases = (*aliases, "Manipulator")
        elif rname == "Manipulator" and "Manip" not in aliases:
            aliases = (*aliases, "Manip")
        common = {
            "name": rname,
            "aliases": aliases,
            "kind": spec.kind,
            "sensor": sensor,
            "actuator": actuator,
        }
        idx: tuple[int, ...]
        if spec.kind == BASE:
            idx = (0, 1, 2)
            return Resource(
                **common,
                indices=idx,
                coordinates=tuple(names[i] for i in idx),
                joints=(ROOT_JOINT,),
                frames=(self.base_frame,),
                lower=tuple(lower[i] for i in idx),
                upper=tuple(upper[i] for i in idx),
                velocity=tuple(velocity[i] for i in idx),
                grid_cells=spec.grid.cells if spec.grid else None,
                grid_indices=(0, 1) if spec.grid else (),
            )
        if spec.kind == GRIPPER:
            idx = (len(names) - 1,)
            return Resource(
                **common,
                indices=idx,
                coordinates=(_OPENING,),
                joints=(spec.joint,) if spec.joint else (),
                lower=(lower[idx[0]],),
                upper=(upper[idx[0]],),
                velocity=(velocity[idx[0]],),
            )
        assert spec.joints is not None
        manip_joints = names[arm_idx[0] : arm_idx[-1] + 1]
        is_main = rname == self.manip_name
        if not is_main:
            for j in spec.joints:
                if j not in manip_joints:
                    raise self.file.error(
                        ("resources", rname, "joints"),
                        f"joint {j!r} is not one of {self.manip_name}'s joints; an arm "
                        f"resource other than {self.manip_name} binds a subset of them",
                        choices=tuple(manip_joints),
                    )
            order = [manip_joints.index(j) for j in spec.joints]
            if order != sorted(order):
                raise self.file.error(
                    ("resources", rname, "joints"), "joints must be listed base to tip"
                )
            if spec.links:
                raise self.file.error(
                    ("resources", rname, "links"),
                    f"link capsules belong to {self.manip_name}, the whole arm",
                )
            if spec.voxels is not None:
                raise self.file.error(
                    ("resources", rname, "voxels"),
                    f"the voxel map belongs to {self.manip_name}, the whole arm",
                )
        idx = tuple(arm_idx[0] + manip_joints.index(j) for j in spec.joints)
        ee = spec.ee or (self.manip.ee if not is_main else None) or "ee"
        self._frame(model, ee, ("resources", rname, "ee"), what="end-effector frame")
        base_frame = spec.base_frame or manip_base_frame
        if not is_main and spec.base_frame is not None:
            self._frame(model, base_frame, ("resources", rname, "base_frame"))
        lo = tuple(lower[i] for i in idx)
        hi = tuple(upper[i] for i in idx)
        if spec.limits is not None and not is_main:
            lo = tuple(a for a, _ in spec.limits)
            hi = tuple(b for _, b in spec.limits)
        vel = tuple(spec.velocity) if spec.velocity is not None else tuple(velocity[i] for i in idx)
        grid = spec.grid
        if grid is not None:
            self._check_cell_width(
                rname, grid.cells, grid.lower or lo, grid.upper or hi, idx, layout
            )
        frames = (base_frame, *chain.point_names, ee) if is_main else (base_frame, ee)
        return Resource(
            **common,
            indices=idx,
            coordinates=tuple(names[i] for i in idx),
            joints=tuple(spec.joints),
            frames=tuple(dict.fromkeys(frames)),
            lower=lo,
            upper=hi,
            velocity=vel,
            ee=ee,
            base_frame=base_frame,
            grid_cells=grid.cells if grid else None,
            grid_lower=(grid.lower or lo) if grid else None,
            grid_upper=(grid.upper or hi) if grid else None,
            grid_indices=idx if grid else (),
            links=tuple(
                LinkSegment(start=link.from_, end=link.to, radius=link.radius)
                for link in spec.links
            ),
            voxels=spec.voxels if is_main else None,
        )


@dataclass
class _Layout:
    """The control coordinates as the build lays them out, one :meth:`add` each."""

    names: list[str] = field(default_factory=list)
    units: list[str] = field(default_factory=list)
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    velocity: list[float] = field(default_factory=list)
    neutral: list[float] = field(default_factory=list)
    owner: list[tuple[int, int]] = field(default_factory=list)  # (joint id or -1, sub-index)
    joints: list[tuple[int, int, int, float, float]] = field(default_factory=list)
    base_q: int = -1
    base_v: int = -1

    @property
    def n(self) -> int:
        return len(self.names)

    def add(
        self,
        name: str,
        unit: str,
        lower: float,
        upper: float,
        velocity: float,
        neutral: float,
        owner: tuple[int, int],
        joint: tuple[int, int, float, float] | None = None,
    ) -> None:
        """One coordinate; ``joint`` = (q index, v index, scale, offset) when a joint drives it."""
        if joint is not None:
            self.joints.append((self.n, *joint))
        self.names.append(name)
        self.units.append(unit)
        self.lower.append(float(lower))
        self.upper.append(float(upper))
        self.velocity.append(float(velocity))
        self.neutral.append(float(neutral))
        self.owner.append(owner)

    def coordinate_map(self, model: pin.Model) -> CoordinateMap:
        rows = list(zip(*self.joints, strict=True)) if self.joints else [(), (), (), (), ()]
        return CoordinateMap(
            names=tuple(self.names),
            units=tuple(self.units),
            base_q=self.base_q,
            base_v=self.base_v,
            joint_ctrl=np.array(rows[0], dtype=np.int64),
            joint_q=np.array(rows[1], dtype=np.int64),
            joint_v=np.array(rows[2], dtype=np.int64),
            scale=np.array(rows[3], dtype=np.float64),
            offset=np.array(rows[4], dtype=np.float64),
            template=pin.neutral(model),
            nv=model.nv,
        )


def _ancestry(model: pin.Model, owner: list[tuple[int, int]]) -> np.ndarray:
    """before[k, i]: coordinate k is coordinate i or lies on its chain toward the root."""
    n = len(owner)
    out = np.zeros((n, n), dtype=np.bool_)
    supports = {j: set(model.supports[j]) for j, _ in owner if j >= 0}
    for k, (jk, sk) in enumerate(owner):
        for i, (ji, si) in enumerate(owner):
            if jk < 0 or ji < 0:
                out[k, i] = k <= i
            elif jk == ji:
                out[k, i] = sk <= si
            else:
                out[k, i] = jk in supports[ji]
    return out
