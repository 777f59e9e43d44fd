"""Pinocchio models from URDF files: loading, a planar root, and mounting an arm on a base.

Pinocchio's URDF parser (urdfdom) reports problems by printing to the C++ standard
error and then raising a bare ``ValueError``. :func:`load_urdf` captures that output
at the file-descriptor level so the user sees urdfdom's reason inside one
:class:`UrdfError`, which :mod:`cbdsl.robot.builder` turns into a
:class:`~cbdsl.errors.RobotFileError` at the file's ``urdf``/``erd`` key.

:func:`mount_arm` builds a mobile manipulator from an arm URDF: a planar root joint
(x, y, θ) whose body is the declared base, a mount frame on it, and the arm's joints
and frames copied under that frame. Arm frames whose names clash with the base's
(SO-100's root link is called ``base``) are renamed ``arm_<name>``.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

__all__ = [
    "ROOT_JOINT",
    "UrdfError",
    "frame_indices",
    "load_urdf",
    "mount_arm",
    "placement",
]

#: The name Pinocchio gives a root joint added by the URDF parser; we use it too.
ROOT_JOINT = "root_joint"


class UrdfError(Exception):
    """A URDF that Pinocchio cannot read; ``str()`` is the reason in words."""


def frame_indices(model: pin.Model) -> dict[str, int]:
    """Each frame name's index; a link (or added) frame wins over a joint frame of the same name.

    URDFs may name a joint like a link (SO-100's ``gripper`` is both the fixed jaw's
    link and the moving jaw's joint), and Pinocchio then refuses to look the name up.
    We resolve it to the link, which is what a robot file means by a frame.
    """
    out: dict[str, int] = {}
    for i, f in enumerate(model.frames):
        known = out.get(f.name)
        if known is None or (
            model.frames[known].type == pin.FrameType.JOINT and f.type != pin.FrameType.JOINT
        ):
            out[f.name] = i
    return out


def placement(xyz: Sequence[float], rpy: Sequence[float]) -> pin.SE3:
    """The rigid transform of a URDF ``<origin xyz rpy>``: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    rotation = pin.rpy.rpyToMatrix(float(rpy[0]), float(rpy[1]), float(rpy[2]))
    return pin.SE3(rotation, np.asarray(xyz, dtype=float))


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Collect what C++ code writes to file descriptor 2 while the block runs."""
    lines: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable fd 2: nothing to capture
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(tmp.read().decode("utf-8", errors="replace").splitlines())


def _reason(lines: list[str]) -> str:
    """urdfdom's messages (``Error: …`` lines) without the C++ source locations."""
    out = []
    for line in lines:
        text = line.strip()
        if text.startswith("Error:"):
            text = text[len("Error:") :].strip()
            if text:
                out.append(text)
    return "; ".join(out)


def load_urdf(path: Path, *, planar_root: bool, text: str | None = None) -> pin.Model:
    """The Pinocchio model of a URDF file, with a planar root joint when ``planar_root``.

    With ``text`` (the file's contents, already checked by
    :mod:`cbdsl.robot.urdf_tree`) Pinocchio parses that text and does not read the
    file again. Raises :class:`UrdfError` when the file is missing or not a valid URDF.
    """
    if text is None and not path.is_file():
        raise UrdfError(f"no such URDF file: {path}")
    with _captured_stderr() as lines:
        try:
            if text is not None:
                if planar_root:
                    model = pin.buildModelFromXML(text, pin.JointModelPlanar())
                else:
                    model = pin.buildModelFromXML(text)
            elif planar_root:
                model = pin.buildModelFromUrdf(str(path), pin.JointModelPlanar())
            else:
                model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError with C++ text
            model = None
            failure = str(exc)
    if model is None:
        reason = _reason(lines) or failure
        raise UrdfError(f"cannot read the URDF {path}: {reason}")
    return model


def mount_arm(
    arm: pin.Model, base_frame: str, mount_frame: str, mount: pin.SE3
) -> tuple[pin.Model, dict[str, str]]:
    """A planar-base model carrying ``arm`` at ``mount`` (relative to ``base_frame``).

    Returns the model and the renamed arm frames (old name → new name).
    """
    model = pin.Model()
    model.name = arm.name
    root = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), ROOT_JOINT)
    model.appendBodyToJoint(root, pin.Inertia.Zero(), pin.SE3.Identity())
    model.addJointFrame(root, -1)
    base_id = model.addBodyFrame(base_frame, root, pin.SE3.Identity(), -1)
    mount_id = model.addFrame(pin.Frame(mount_frame, root, base_id, mount, pin.FrameType.OP_FRAME))
    joints = {0: root}
    for j in range(1, arm.njoints):
        parent = int(arm.parents[j])
        where = arm.jointPlacements[j] if parent != 0 else mount * arm.jointPlacements[j]
        jm = arm.joints[j]
        vs, qs = slice(jm.idx_v, jm.idx_v + jm.nv), slice(jm.idx_q, jm.idx_q + jm.nq)
        new = model.addJoint(
            joints[parent],
            jm,
            where,
            arm.names[j],
            arm.effortLimit[vs],
            arm.velocityLimit[vs],
            arm.lowerPositionLimit[qs],
            arm.upperPositionLimit[qs],
        )
        model.appendBodyToJoint(new, arm.inertias[j], pin.SE3.Identity())
        joints[j] = new
    base_names = {f.name for f in model.frames}
    arm_names = {f.name for f in arm.frames}
    renamed: dict[str, str] = {}
    for name in sorted(base_names & arm_names - {"universe"}):
        new = f"arm_{name}"
        while new in base_names or new in arm_names:
            new = f"arm_{new}"
        renamed[name] = new
    frames = {0: mount_id}
    for i in range(1, len(arm.frames)):
        f = arm.frames[i]
        name = renamed.get(f.name, f.name)
        where = f.placement if f.parentJoint != 0 else mount * f.placement
        frames[i] = model.addFrame(
            pin.Frame(name, joints[f.parentJoint], frames[f.parentFrame], where, f.type, f.inertia),
            False,
        )
    return model, renamed
