"""A run as a ROS 2 bag (rosbag2, sqlite3, CDR; written with the pure-Python ``rosbags``).

:func:`write_rosbag` writes one message per topic per control tick, stamped
with the simulated time (a bag of a run starts at t = 0; play it with
``use_sim_time``):

* ``/tf`` (``tf2_msgs/msg/TFMessage``): ``odom → base_link`` (the base pose
  x, y, θ on the floor), ``base_link →`` each arm link frame (from forward
  kinematics, the frames the arm's links run between, named as in the robot's
  URDF), and ``odom → object/NAME`` for each object (its centre);
* ``/joint_states`` (``sensor_msgs/msg/JointState``): the arm joints [rad]
  and the gripper opening [m], measured;
* ``/odom`` (``nav_msgs/msg/Odometry``): the base pose, and its twist in
  ``base_link`` from the measured motion to the next tick [m/s, rad/s];
* ``/cbdsl/events`` (``std_msgs/msg/String``): each event of the log as
  JSON (time [s], kind, step, detail and its data), stamped at its time.

A robot without a mobile base has no ``/odom`` and hangs its arm's frames
from ``odom`` at the world's start pose.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from cbdsl.errors import CbdslIOError
from cbdsl.report import replay as rp
from cbdsl.report.log import RunLog

__all__ = ["BASE_FRAME", "ODOM_FRAME", "TOPICS", "write_rosbag"]

#: The world frame of the bag and the base's frame.
ODOM_FRAME, BASE_FRAME = "odom", "base_link"

#: Topic → message type, as written.
TOPICS: dict[str, str] = {
    "/tf": "tf2_msgs/msg/TFMessage",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/odom": "nav_msgs/msg/Odometry",
    "/cbdsl/events": "std_msgs/msg/String",
}


def _stamp(T: Any, time: float) -> Any:
    ns = round(time * 1e9)
    return T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix."""
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    q.normalize()
    return float(q.x), float(q.y), float(q.z), float(q.w)


def _yaw_rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class _Messages:
    """Builders of the bag's messages from one typestore."""

    def __init__(self, typestore: Any) -> None:
        self.T = typestore.types

    def header(self, time: float, frame: str) -> Any:
        return self.T["std_msgs/msg/Header"](stamp=_stamp(self.T, time), frame_id=frame)

    def transform(self, time: float, parent: str, child: str, p: Any, rot: np.ndarray) -> Any:
        T = self.T
        x, y, z, w = _quaternion(rot)
        return T["geometry_msgs/msg/TransformStamped"](
            header=self.header(time, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](
                    x=float(p[0]), y=float(p[1]), z=float(p[2])
                ),
                rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
            ),
        )

    def odometry(self, time: float, pose: tuple[float, float, float], twist: np.ndarray) -> Any:
        T = self.T
        x, y, th = pose
        qx, qy, qz, qw = _quaternion(_yaw_rotation(th))
        vec = T["geometry_msgs/msg/Vector3"]
        return T["nav_msgs/msg/Odometry"](
            header=self.header(time, ODOM_FRAME),
            child_frame_id=BASE_FRAME,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
                ),
                covariance=np.zeros(36),
            ),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=vec(x=float(twist[0]), y=float(twist[1]), z=0.0),
                    angular=vec(x=0.0, y=0.0, z=float(twist[2])),
                ),
                covariance=np.zeros(36),
            ),
        )


def _base_twists(poses: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Forward, lateral [m/s] and turn [rad/s] rates in the base frame, tick to next tick."""
    out = np.zeros((len(poses), 3))
    for i in range(len(poses) - 1):
        dt = times[i + 1] - times[i]
        if dt <= 0:
            continue
        dx, dy = poses[i + 1, :2] - poses[i, :2]
        th = poses[i, 2]
        dth = math.remainder(poses[i + 1, 2] - th, 2 * math.pi)
        c, s = math.cos(th), math.sin(th)
        out[i] = ((c * dx + s * dy) / dt, (-s * dx + c * dy) / dt, dth / dt)
    return out


def _joint_names(bound: Any, log: RunLog) -> tuple[list[str], list[int]]:
    """Names and control indices of the arm joints and the gripper, in that order."""
    act = bound.actuation
    idx = list(range(*act.arm.indices(len(log.coordinates)))) if act.arm is not None else []
    if act.gripper is not None:
        idx.append(act.gripper)
    return [log.coordinates[k] for k in idx], idx


def _link_frames(bound: Any) -> tuple[str, ...]:
    robot = bound.robot_model
    names = [n for n in robot.chain.point_names]
    ee = robot.manip.ee
    if ee and ee not in names:
        names.append(ee)
    return tuple(dict.fromkeys(names))


def _clear(out: Path) -> None:
    """Make way for a bag at ``out``: an earlier bag there is replaced, anything else refused."""
    if not out.exists():
        return
    if not out.is_dir():
        raise CbdslIOError(f"cannot write a bag to {out}: it is a file")
    if any(out.iterdir()) and not (out / "metadata.yaml").is_file():
        raise CbdslIOError(f"cannot write a bag to {out}: it holds files that are not a bag")
    try:
        shutil.rmtree(out)
    except OSError as exc:
        raise CbdslIOError(f"cannot replace the bag in {out}: {exc}") from None


def write_rosbag(bound: Any, log: RunLog, directory: str | Path) -> Path:
    """Write ``log`` of the run of ``bound`` as a ROS 2 bag in the folder ``directory``.

    The folder is made; an empty one, or one holding an earlier bag (a
    ``metadata.yaml``), is replaced; one holding other files is refused.
    """
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    out = Path(directory)
    _clear(out)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    msgs = _Messages(typestore)
    robot = bound.robot_model
    has_base = bound.actuation.base is not None
    names, idx = _joint_names(bound, log)
    frames = _link_frames(bound)
    times = log.times()
    poses = np.array([rp.base_pose(bound, t.q) for t in log.ticks]).reshape(-1, 3)
    twists = _base_twists(poses, times)
    tracks = rp.object_tracks(bound.world_model, log)
    parent = BASE_FRAME if has_base else ODOM_FRAME
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with Writer(out, version=8) as writer:
            conns = {
                topic: writer.add_connection(topic, kind, typestore=typestore)
                for topic, kind in TOPICS.items()
                if has_base or topic != "/odom"
            }

            def put(topic: str, time: float, msg: Any) -> None:
                data = typestore.serialize_cdr(msg, TOPICS[topic])
                writer.write(conns[topic], round(time * 1e9), data)

            for i, tick in enumerate(log.ticks):
                t = float(tick.time)
                x, y, th = poses[i]
                base_rot = _yaw_rotation(th)
                base_pos = np.array([x, y, 0.0])
                transforms = []
                if has_base:
                    transforms.append(msgs.transform(t, ODOM_FRAME, BASE_FRAME, base_pos, base_rot))
                for name in frames:
                    p, rot = robot.frame_pose(tick.q, name)
                    if has_base:  # the link's pose relative to the base
                        p, rot = base_rot.T @ (np.asarray(p) - base_pos), base_rot.T @ rot
                    transforms.append(msgs.transform(t, parent, name, p, rot))
                for track in tracks:
                    if np.isfinite(track.positions[i]).all():
                        transforms.append(
                            msgs.transform(
                                t, ODOM_FRAME, f"object/{track.name}", track.positions[i], np.eye(3)
                            )
                        )
                put("/tf", t, typestore.types["tf2_msgs/msg/TFMessage"](transforms=transforms))
                put(
                    "/joint_states",
                    t,
                    typestore.types["sensor_msgs/msg/JointState"](
                        header=msgs.header(t, parent),
                        name=names,
                        position=np.asarray(tick.q, dtype=float)[idx],
                        velocity=np.zeros(0),
                        effort=np.zeros(0),
                    ),
                )
                if has_base:
                    put("/odom", t, msgs.odometry(t, (x, y, th), twists[i]))
            for e in log.events:
                record = {"time": e.time, "kind": e.kind, "step": e.step, "detail": e.detail}
                record.update({k: _plain(v) for k, v in e.data.items()})
                text = json.dumps(record, ensure_ascii=False)
                put(
                    "/cbdsl/events",
                    float(e.time),
                    typestore.types["std_msgs/msg/String"](data=text),
                )
    except OSError as exc:
        raise CbdslIOError(f"cannot write a bag to {out}: {exc}") from None
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return value
