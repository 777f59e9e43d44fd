"""The ROS 2 bag of a run, read back with the same library and compared with the run's log."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cbdsl.binding.binder import bind
from cbdsl.errors import CbdslIOError
from cbdsl.report.rosbag import BASE_FRAME, ODOM_FRAME, TOPICS, write_rosbag
from cbdsl.report.writers import write_events
from cbdsl.running import RunSettings, run_bound
from cbdsl.syntax import parse_policy


@pytest.fixture(scope="module")
def run():
    """Experiment 1's composition for 2.5 s: the base drives off while the hand holds the line."""
    text = Path("policies/experiment1.cb").read_text(encoding="utf-8")
    bound = bind(parse_policy(text, file="policies/experiment1.cb"))
    log = run_bound(bound, RunSettings(backend="kinematic", max_time=2.5)).log
    return bound, log


@pytest.fixture(scope="module")
def bag(run, tmp_path_factory):
    """Every message of the bag, deserialized: topic → [(timestamp [ns], message)]."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bound, log = run
    folder = write_rosbag(bound, log, tmp_path_factory.mktemp("bags") / "run")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    out: dict[str, list] = {}
    with Reader(folder) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append(
                (stamp, typestore.deserialize_cdr(raw, conn.msgtype))
            )
    return out


def _yaw(q) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2))


def _rotate(q, v: np.ndarray) -> np.ndarray:
    u = np.array([q.x, q.y, q.z])
    return v + 2 * np.cross(u, np.cross(u, v) + q.w * v)


def test_joint_states_are_the_logged_joints(run, bag) -> None:
    log = run[1]
    q = log.q_history()
    msgs = bag["/joint_states"]
    assert len(msgs) == len(log.ticks) > 20
    names = list(msgs[0][1].name)
    assert names == ["theta1", "theta2", "theta3", "theta4", "theta5", "opening"]
    cols = [log.coordinates.index(n) for n in names]
    positions = np.array([m.position for _, m in msgs])
    np.testing.assert_allclose(positions, q[:, cols], rtol=0, atol=1e-12)
    stamps = np.array([s for s, _ in msgs]) / 1e9
    np.testing.assert_allclose(stamps, log.times(), atol=1e-9)
    assert np.ptp(q[:, cols[:5]], axis=0).max() > 1e-3, "the arm should have moved"


def test_odometry_is_the_logged_base_pose(run, bag) -> None:
    _, log = run
    q = log.q_history()
    odom = [m for _, m in bag["/odom"]]
    assert len(odom) == len(log.ticks)
    xyth = np.array(
        [
            [m.pose.pose.position.x, m.pose.pose.position.y, _yaw(m.pose.pose.orientation)]
            for m in odom
        ]
    )
    np.testing.assert_allclose(xyth[:, :2], q[:, :2], atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (xyth[:, 2] - q[:, 2]))), 0.0, atol=1e-9)
    assert np.linalg.norm(q[-1, :2] - q[0, :2]) > 0.01, "the base should have moved"
    # the twist (in the base frame) times the period is each step of the path
    v = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y] for m in odom])
    step = np.linalg.norm(np.diff(q[:, :2], axis=0), axis=1)
    np.testing.assert_allclose(
        np.linalg.norm(v[:-1], axis=1) * np.diff(log.times()), step, atol=1e-12
    )
    turn = np.array([m.twist.twist.angular.z for m in odom])
    np.testing.assert_allclose(turn[:-1] * np.diff(log.times()), np.diff(q[:, 2]), atol=1e-12)


def test_tf_chains_base_and_links_to_the_logged_hand(run, bag) -> None:
    bound, log = run
    q = log.q_history()
    ee_frame = bound.robot_model.manip.ee
    for i, (_, msg) in enumerate(bag["/tf"]):
        by_child = {t.child_frame_id: t for t in msg.transforms}
        base = by_child[BASE_FRAME]
        assert base.header.frame_id == ODOM_FRAME
        b = base.transform
        assert (b.translation.x, b.translation.y) == pytest.approx(tuple(q[i, :2]), abs=1e-12)
        hand = by_child[ee_frame]
        assert hand.header.frame_id == BASE_FRAME
        t = hand.transform.translation
        world = np.array([b.translation.x, b.translation.y, b.translation.z]) + _rotate(
            b.rotation, np.array([t.x, t.y, t.z])
        )
        np.testing.assert_allclose(world, log.ticks[i].ee, atol=1e-9)
        assert set(by_child) >= set(bound.robot_model.chain.point_names)


def test_events_are_the_event_log_as_json(run, bag, tmp_path) -> None:
    _, log = run
    write_events(log, tmp_path / "events.jsonl")
    expected = [json.loads(line) for line in (tmp_path / "events.jsonl").open(encoding="utf-8")]
    got = [json.loads(m.data) for _, m in bag["/cbdsl/events"]]
    assert len(got) == len(expected) == len(log.events) > 0
    for g, e in zip(got, expected, strict=True):
        assert g["kind"] == e["kind"] and g["step"] == e["step"] and g["detail"] == e["detail"]
        assert g["time"] == pytest.approx(e["time"], abs=1e-6)
    stamps = [s for s, _ in bag["/cbdsl/events"]]
    assert stamps == [round(e.time * 1e9) for e in log.events]


def test_a_bag_replaces_an_earlier_bag_but_no_other_files(run, tmp_path) -> None:
    from rosbags.rosbag2 import Reader

    bound, log = run
    folder = write_rosbag(bound, log, tmp_path / "bag")
    short = type(log)(coordinates=log.coordinates, ticks=log.ticks[:3], events=log.events)
    write_rosbag(bound, short, folder)
    with Reader(folder) as reader:
        assert {c.topic: c.msgcount for c in reader.connections}["/joint_states"] == 3
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "keep.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(CbdslIOError, match="not a bag"):
        write_rosbag(bound, log, tmp_path / "notes")
    assert (tmp_path / "notes" / "keep.txt").read_text(encoding="utf-8") == "mine"
    with pytest.raises(CbdslIOError, match="is a file"):
        write_rosbag(bound, log, tmp_path / "notes" / "keep.txt")
