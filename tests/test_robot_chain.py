"""Batch link kinematics (numba) against Pinocchio, and link segments in the world."""

from __future__ import annotations

import numpy as np
import pytest

from cbdsl.robot import RobotModel, load_robot

ROBOTS = ["pioneer2_edubot", "tiago", "so100_rover", "panda_rover"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return load_robot(request.param)


def _arm_samples(robot: RobotModel, rng: np.random.Generator, n: int) -> np.ndarray:
    manip = robot.manip
    return rng.uniform(np.array(manip.lower), np.array(manip.upper), size=(n, manip.dof))


def test_batch_points_match_pinocchio(robot: RobotModel, rng: np.random.Generator) -> None:
    Q = _arm_samples(robot, rng, 200)
    points = robot.link_points_batch(Q)
    assert points.shape == (200, robot.chain.n_points, 3)
    base = rng.uniform(-3, 3, 3)
    for s in range(0, 200, 7):
        q = robot.configuration(base=base, arm=Q[s])
        origin, rotation = robot.arm_base_pose(q)
        for m, frame in enumerate(robot.chain.point_names):
            world = robot.frame_position(q, frame)
            np.testing.assert_allclose(origin + rotation @ points[s, m], world, atol=1e-12)


def test_link_segments_pair_the_points(robot: RobotModel, rng: np.random.Generator) -> None:
    q = robot.configuration(base=[0.5, -1.0, 0.3], arm=_arm_samples(robot, rng, 1)[0])
    segments = robot.link_segments(q)
    links = robot.manip.links
    assert segments.shape == (len(links), 2, 3)
    assert robot.link_radii.shape == (len(links),)
    for i, link in enumerate(links):
        np.testing.assert_allclose(segments[i, 0], robot.frame_position(q, link.start), atol=1e-12)
        np.testing.assert_allclose(segments[i, 1], robot.frame_position(q, link.end), atol=1e-12)
    # the batch points, paired the same way, give the same segments in the arm base frame
    origin, rotation = robot.arm_base_pose(q)
    local = robot.link_points_batch(q[list(robot.manip.indices)])[0][robot.link_point_pairs]
    np.testing.assert_allclose(origin + local @ rotation.T, segments, atol=1e-12)


def test_links_form_a_connected_arm(robot: RobotModel) -> None:
    """Each link starts where the previous one ended, from the arm base outwards."""
    pairs = robot.link_point_pairs
    assert all(pairs[i + 1, 0] == pairs[i, 1] for i in range(len(pairs) - 1))
    assert robot.chain.point_names[-1] == "ee"


def test_out_argument_and_shapes(robot: RobotModel) -> None:
    dof = robot.manip.dof
    out = np.empty((3, robot.chain.n_points, 3))
    got = robot.link_points_batch(np.zeros((3, dof)), out=out)
    assert got is out
    assert robot.link_points_batch(np.zeros((0, dof))).shape == (0, robot.chain.n_points, 3)
    with pytest.raises(ValueError, match="arm joints"):
        robot.link_points_batch(np.zeros((2, dof + 1)))
    with pytest.raises(ValueError, match="C-contiguous float64"):
        robot.link_points_batch(np.zeros((3, dof)), out=np.empty((3, 1, 3)))


def test_thesis_grid_centres_in_one_batch() -> None:
    """All 1,048,576 centres of the thesis arm grid at once, spot-checked against Pinocchio."""
    robot = load_robot("pioneer2_edubot")
    spec = robot.manip.grid_spec()
    axes = [
        spec.lower[d] + (np.arange(c) + 0.5) * spec.spacing[d] for d, c in enumerate(spec.cells)
    ]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, spec.ndim)
    assert Q.shape == (1_048_576, 5)
    points = robot.link_points_batch(Q)
    rng = np.random.default_rng(7)
    origin, rotation = robot.arm_base_pose(robot.neutral)
    for s in rng.integers(0, len(Q), 20):
        q = robot.configuration(arm=Q[s])
        tip = robot.frame_position(q, "ee")
        np.testing.assert_allclose(origin + rotation @ points[s, -1], tip, atol=1e-12)
