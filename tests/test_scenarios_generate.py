"""Generated scenarios: deterministic, valid worlds, and targets placed as their labels say."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.scenarios.generate import BASE_TOL, KINDS, MIN_DOOR_MARGIN, generate, policy_text
from cbdsl.scenarios.reach import arm_samples
from cbdsl.scenarios.shortest import DEFAULT_CELL, clearance_grid, shortest_path
from cbdsl.syntax import parse_policy
from cbdsl.world import affects_base, load_world
from cbdsl.world.targets import LineTarget, PointTarget, PostureTarget

ROBOT = "pioneer2_edubot"
SEEDS = (0, 1)


@functools.cache
def _gen(kind: str, seed: int):
    """One generation per (kind, seed) for the whole module (scenarios are frozen)."""
    return generate(kind, ROBOT, seed)


@pytest.fixture(scope="module")
def arm():
    return arm_samples(ROBOT)


def _load(scenario, tmp_path):
    path = tmp_path / f"{scenario.name}.toml"
    path.write_text(scenario.world, encoding="utf-8")
    return load_world(str(path)), path


def _base_frame(p, pose) -> np.ndarray:
    """World point ``p`` [m] in the frame of a base at ``pose`` (x, y, θ)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = p[0] - pose[0], p[1] - pose[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, p[2]])


def test_the_same_seed_gives_the_same_scenario_and_another_seed_another() -> None:
    a, b, c = (generate("line_hold", ROBOT, s) for s in (0, 0, 1))
    assert a == b
    assert a.world != c.world


@pytest.mark.parametrize("kind", KINDS)
def test_worlds_load_and_start_and_goal_are_free_and_connected(kind, tmp_path) -> None:
    for seed in SEEDS:
        sc = _gen(kind, seed)
        world, _ = _load(sc, tmp_path)
        height = 0.215
        grid = clearance_grid(world, height)
        ends = np.array([sc.start, sc.goal])
        assert (grid.at(ends) > sc.footprint_radius).all()
        assert sc.shortest_m >= math.dist(sc.start, sc.goal) - 1e-9
        assert world.targets["B"].tolerance == BASE_TOL
        if sc.door_width is not None:
            assert sc.door_width >= 2 * sc.footprint_radius + MIN_DOOR_MARGIN - 1e-9
            assert any(affects_base(ob, height) for ob in world.obstacles.values())


@settings(max_examples=4)
@given(seed=st.integers(0, 10**6), kind=st.sampled_from(["base_door", "posture"]))
def test_no_passage_on_the_way_is_narrower_than_the_footprint_plus_the_margin(
    seed, kind, tmp_path_factory
) -> None:
    sc = _gen(kind, seed)
    world, _ = _load(sc, tmp_path_factory.mktemp("w"))
    grid = clearance_grid(world, 0.215)
    wide = sc.footprint_radius + MIN_DOOR_MARGIN / 2 - DEFAULT_CELL
    assert shortest_path(grid, wide, sc.start, sc.goal).length is not None
    assert sc.door_width is None or sc.door_width >= 2 * sc.footprint_radius + MIN_DOOR_MARGIN


@pytest.mark.parametrize("kind", ["base_clutter", "base_door"])
def test_base_kinds_put_obstacles_in_the_way(kind) -> None:
    detours = [_gen(kind, s) for s in SEEDS]
    # at least one of the seeds forces a detour from the straight line
    assert any(sc.shortest_m > math.dist(sc.start, sc.goal) + 0.05 for sc in detours)


def test_a_line_held_all_the_way_is_reachable_from_every_base_pose_along_the_way(
    arm, tmp_path
) -> None:
    for seed in SEEDS:
        sc = _gen("line_hold", seed)
        world, _ = _load(sc, tmp_path)
        line = world.targets["line"]
        assert isinstance(line, LineTarget) and sc.reachable
        a, b = np.array(sc.start), np.array(sc.goal)
        theta = math.atan2(*(b - a)[::-1])
        assert math.isclose(world.start.heading, theta, abs_tol=1e-3)
        start, end = np.array(line.start), np.array(line.end)
        d = (end - start) / np.linalg.norm(end - start)
        for t in np.linspace(0.0, 1.0, 5):
            pose = (*(a + t * (b - a)), theta)
            # the line's point level with the hand's offset: the projection of the base
            # onto the line shifted by the hand's forward offset, which is dense in reach
            foot = start + np.dot(np.r_[pose[:2], start[2]] - start, d) * d
            hand = _base_frame(foot, pose)
            candidates = [hand + np.array([x, 0.0, 0.0]) for x in np.arange(-0.1, 0.65, 0.01)]
            assert any(arm.dense_at(p) for p in candidates), (seed, t)


def test_a_line_that_ends_early_is_out_of_reach_from_b(arm, tmp_path) -> None:
    for seed in SEEDS:
        sc = _gen("line_short", seed)
        world, _ = _load(sc, tmp_path)
        line = world.targets["line"]
        assert not sc.reachable
        start, end = np.array(line.start), np.array(line.end)
        b = np.array(sc.goal)
        ts = np.linspace(0.0, 1.0, 200)[:, None]
        nearest = np.min(np.linalg.norm(start[:2] + ts * (end - start)[:2] - b, axis=1))
        assert nearest > arm.reach() + 0.2 - 1e-6


def test_a_point_is_densely_reachable_from_its_goal_pose(arm, tmp_path) -> None:
    for seed in SEEDS:
        sc = _gen("point_reach", seed)
        world, _ = _load(sc, tmp_path)
        point = world.targets["grasp"]
        b = world.targets["B"]
        assert isinstance(point, PointTarget) and b.heading is not None
        hand = _base_frame(point.point, (*b.base, b.heading))
        assert arm.dense_at(hand)


def test_postures_are_compact_and_within_the_limits(arm, tmp_path) -> None:
    for seed in SEEDS:
        sc = _gen("posture", seed)
        world, _ = _load(sc, tmp_path)
        for name in ("stow", "hold"):
            posture = world.targets[name]
            assert isinstance(posture, PostureTarget)
            q = np.radians(posture.joints_deg)
            hit = np.flatnonzero(
                np.all(np.isclose(np.degrees(arm.joints), posture.joints_deg, atol=1e-3), axis=1)
            )
            assert len(hit) and hit[0] in arm.compact()
            assert arm.extent(int(hit[0])) <= sc.footprint_radius
            assert q.shape == (5,)


def test_the_policy_names_the_world_by_path_and_parses(tmp_path) -> None:
    sc = _gen("line_short", 0)
    _, path = _load(sc, tmp_path)
    text = policy_text(sc, path, "search")
    policy = parse_policy(text, file="scenario.cb")
    assert str(path) in text and "option subject_to = search" in text
    assert policy.statements
