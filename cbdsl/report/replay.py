"""What a replay of a run shows, as arrays: the robot's geometry and the objects, tick by tick.

The HTML report (:mod:`cbdsl.report.html`) and the ROS 2 bag
(:mod:`cbdsl.report.rosbag`) both draw on this module; nothing here plots.

* :func:`frame_ticks` is the decimation rule of the 3-D replay: every
  ``k``-th tick, ``k = ceil(n_ticks / max_frames)``, and always the last.
* :func:`robot_geometry` is the robot at one configuration: the arm's link
  segments from forward kinematics, the gripper's jaws and the base outline.
* :func:`object_tracks` is each object's centre over the run: from the ticks'
  recorded object poses when the log has them, otherwise reconstructed from the
  grasp and release events (a held object rides at the hand).

Times are simulated seconds [s], positions world metres [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cbdsl.report.log import RunLog

__all__ = [
    "MAX_FRAMES",
    "ObjectTrack",
    "RobotGeometry",
    "base_pose",
    "frame_stride",
    "frame_ticks",
    "grasp_marks",
    "held_intervals",
    "object_tracks",
    "robot_geometry",
]

#: Most frames the 3-D replay holds; longer runs show every k-th tick.
MAX_FRAMES = 400

_CIRCLE_POINTS = 20


def frame_ticks(n_ticks: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Indices of the ticks the replay shows: every ``ceil(n / max_frames)``-th, and the last."""
    if n_ticks <= 0:
        return np.zeros(0, dtype=int)
    every = max(1, math.ceil(n_ticks / max_frames))
    idx = np.arange(0, n_ticks, every)
    if idx[-1] != n_ticks - 1:
        idx = np.append(idx, n_ticks - 1)
    return idx


def frame_stride(n_ticks: int, max_frames: int = MAX_FRAMES) -> int:
    """``k`` of :func:`frame_ticks`: the replay shows every ``k``-th tick."""
    return max(1, math.ceil(n_ticks / max_frames)) if n_ticks > 0 else 1


def base_pose(bound: Any, q: np.ndarray) -> tuple[float, float, float]:
    """The base's ``(x [m], y [m], θ [rad])`` in ``q``; the world's start for a fixed arm."""
    base = bound.actuation.base
    if base is None:
        x, y = bound.world_model.start.base
        return float(x), float(y), float(bound.world_model.start.heading)
    x, y, th = np.asarray(q)[base][:3]
    return float(x), float(y), float(th)


@dataclass(frozen=True)
class RobotGeometry:
    """The robot at one configuration, world frame [m]."""

    links: np.ndarray
    """The arm's link segments: (n_links, 2, 3)."""
    hand: np.ndarray
    """The end effector's position: (3,)."""
    jaws: np.ndarray
    """The gripper's two fingertips, ``opening`` apart across the hand: (2, 3)."""
    footprint: np.ndarray
    """The base outline at the floor and at the base's top: (2, n, 3); empty for no base."""
    heading: np.ndarray
    """The base's heading as a segment from its centre to its rim on top: (2, 3)."""


def _footprint_xy(robot: Any) -> np.ndarray:
    spec = robot.base
    if spec is None:
        return np.zeros((0, 2))
    poly = spec.footprint_polygon
    if poly is not None:
        pts = np.asarray(poly, dtype=float)
        return np.vstack([pts, pts[:1]])
    a = np.linspace(0.0, 2 * math.pi, _CIRCLE_POINTS + 1)
    return spec.footprint_radius * np.column_stack([np.cos(a), np.sin(a)])


def robot_geometry(bound: Any, q: np.ndarray) -> RobotGeometry:
    """Forward kinematics of ``bound.robot_model`` at ``q``: links, hand, jaws, base outline."""
    robot = bound.robot_model
    q = np.asarray(q, dtype=float)
    links = robot.link_segments(q)
    ee = robot.manip.ee or "ee"
    hand, rot = robot.frame_pose(q, ee)
    g = robot.gripper
    opening = float(q[g.indices[0]]) if g is not None else 0.0
    across = np.asarray(rot)[:, 1]
    jaws = np.array([hand + 0.5 * opening * across, hand - 0.5 * opening * across])
    x, y, th = base_pose(bound, q)
    foot = _footprint_xy(robot)
    if len(foot):
        c, s = math.cos(th), math.sin(th)
        xy = foot @ np.array([[c, s], [-s, c]]) + (x, y)
        top = robot.base.height
        footprint = np.stack(
            [np.column_stack([xy, np.zeros(len(xy))]), np.column_stack([xy, np.full(len(xy), top)])]
        )
        r = robot.base.swing_radius
        heading = np.array([[x, y, top], [x + r * c, y + r * s, top]])
    else:
        footprint = np.zeros((0, 0, 3))
        heading = np.zeros((0, 3))
    return RobotGeometry(
        links=links, hand=np.asarray(hand), jaws=jaws, footprint=footprint, heading=heading
    )


@dataclass(frozen=True)
class ObjectTrack:
    """One object's centre [m] at every tick and whether the gripper held it then."""

    name: str
    positions: np.ndarray
    """(n_ticks, 3) [m]."""
    held: np.ndarray
    """(n_ticks,) bool."""
    recorded: bool
    """True when the positions come from the log, False when reconstructed from events."""


def held_intervals(log: RunLog, name: str) -> list[tuple[float, float]]:
    """``(grasp time, release time)`` [s] of each time the gripper held ``name``.

    An interval still open at the end of the run closes at the last tick.
    """
    end = log.ticks[-1].time if log.ticks else 0.0
    out: list[tuple[float, float]] = []
    start: float | None = None
    for e in log.events:
        if e.data.get("subject") != name:
            continue
        if e.kind == "grasp" and start is None:
            start = e.time
        elif e.kind == "release" and start is not None:
            out.append((start, e.time))
            start = None
    if start is not None:
        out.append((start, end))
    return out


def object_tracks(world: Any, log: RunLog) -> list[ObjectTrack]:
    """Every object of ``world`` over the run's ticks (see the module docstring)."""
    names = list(world.objects)
    n = len(log.ticks)
    recorded = any(getattr(t, "objects", ()) for t in log.ticks)
    if recorded:
        for t in log.ticks:
            for o in getattr(t, "objects", ()):
                if o.name not in names:
                    names.append(o.name)
        return [_recorded_track(log, name) for name in names]
    times = np.array([t.time for t in log.ticks])
    ee = log.ee_history()
    tracks = []
    for name in names:
        obj = world.objects[name]
        pos = np.tile(obj.centre, (n, 1)).astype(float)
        held = np.zeros(n, dtype=bool)
        for t0, t1 in held_intervals(log, name):
            rows = (times >= t0) & (times <= t1) & np.isfinite(ee).all(axis=1)
            held |= rows
        # a held object rides at the hand; a released one stays where it was let go
        last = obj.centre.astype(float)
        for i in range(n):
            if held[i]:
                last = ee[i]
            pos[i] = last
        tracks.append(ObjectTrack(name=name, positions=pos, held=held, recorded=False))
    return tracks


def _recorded_track(log: RunLog, name: str) -> ObjectTrack:
    n = len(log.ticks)
    pos = np.full((n, 3), np.nan)
    held = np.zeros(n, dtype=bool)
    for i, t in enumerate(log.ticks):
        for o in getattr(t, "objects", ()):
            if o.name == name:
                pos[i] = o.position
                held[i] = bool(o.held)
    return ObjectTrack(name=name, positions=pos, held=held, recorded=True)


def grasp_marks(log: RunLog, track: ObjectTrack) -> list[tuple[str, np.ndarray, float]]:
    """``(kind, position [m], time [s])`` of each grasp and release of ``track``'s object.

    The position is the object's at the first tick at or after the event.
    """
    times = log.times()
    out = []
    for e in log.events:
        if e.kind not in ("grasp", "release") or e.data.get("subject") != track.name:
            continue
        if not len(times):
            break
        i = min(int(np.searchsorted(times, e.time - 1e-9)), len(times) - 1)
        if np.isfinite(track.positions[i]).all():
            out.append((e.kind, track.positions[i].copy(), float(e.time)))
    return out
