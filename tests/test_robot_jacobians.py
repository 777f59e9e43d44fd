"""Jacobians and manipulability against finite differences and numpy, for every robot.

Finite differences live only here: the library's Jacobians come from Pinocchio and
the manipulability gradient is analytic (``cbdsl.robot.kinematics``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.robot import RobotModel, load_robot, manipulability, manipulability_gradient
from cbdsl.robot.builder import build_robot

ROBOTS = ["pioneer2_edubot", "tiago", "so100_rover", "panda_rover"]
H = 1e-6


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return load_robot(request.param)


def random_q(robot: RobotModel, rng: np.random.Generator) -> np.ndarray:
    """A configuration inside the limits (base anywhere in a 10 m square, any heading)."""
    lower = np.where(np.isfinite(robot.lower), robot.lower, -5.0)
    upper = np.where(np.isfinite(robot.upper), robot.upper, 5.0)
    q = rng.uniform(lower, upper)
    if robot.base_resource is not None:
        q[2] = rng.uniform(-np.pi, np.pi)
    return q


def fd_jacobian(robot: RobotModel, q: np.ndarray, frame: str, dofs: np.ndarray) -> np.ndarray:
    """Central differences of the frame's position and orientation (world-aligned)."""
    out = np.zeros((6, len(dofs)))
    for c, k in enumerate(dofs):
        qp, qm = q.copy(), q.copy()
        qp[k] += H
        qm[k] -= H
        pp, rp = robot.frame_pose(qp, frame)
        pm, rm = robot.frame_pose(qm, frame)
        out[:3, c] = (pp - pm) / (2 * H)
        out[3:, c] = pin.log3(rp @ rm.T) / (2 * H)
    return out


def fd_gradient(robot: RobotModel, q: np.ndarray, frame: str, dofs: np.ndarray) -> np.ndarray:
    out = np.zeros(len(dofs))
    for c, k in enumerate(dofs):
        qp, qm = q.copy(), q.copy()
        qp[k] += H
        qm[k] -= H
        out[c] = (robot.manipulability(qp, frame, dofs) - robot.manipulability(qm, frame, dofs)) / (
            2 * H
        )
    return out


SUBSETS = [("Manip",), ("Base",), ("Base", "Manip"), None]


@pytest.mark.parametrize("subset", SUBSETS, ids=["arm", "base", "base+arm", "all"])
def test_jacobian_matches_finite_differences(
    robot: RobotModel, rng: np.random.Generator, subset: tuple[str, ...] | None
) -> None:
    dofs = robot.dofs(subset)
    for _ in range(10):
        q = random_q(robot, rng)
        for frame in ("ee", robot.manip.base_frame, robot.chain.point_names[2]):
            assert frame is not None
            J = robot.jacobian(q, frame, dofs)
            assert J.shape == (6, len(dofs))
            np.testing.assert_allclose(J, fd_jacobian(robot, q, frame, dofs), atol=2e-6)


def test_frame_kinematics_is_one_consistent_pass(
    robot: RobotModel, rng: np.random.Generator
) -> None:
    q = random_q(robot, rng)
    fk = robot.frame_kinematics(q, "ee", ("Base", "Manip"))
    position, rotation = robot.frame_pose(q, "ee")
    np.testing.assert_allclose(fk.position, position, atol=1e-12)
    np.testing.assert_allclose(fk.rotation, rotation, atol=1e-12)
    np.testing.assert_allclose(fk.jacobian, robot.jacobian(q, "ee", ("Base", "Manip")), atol=1e-12)
    assert list(fk.dofs) == list(robot.dofs(("Base", "Manip")))


def test_base_columns_are_world_frame_rates(robot: RobotModel, rng: np.random.Generator) -> None:
    """ẋ moves every frame along world x, ẏ along world y; θ̇ turns it about the base's z."""
    q = random_q(robot, rng)
    J = robot.jacobian(q, "ee", "Base")
    np.testing.assert_allclose(J[:, 0], [1, 0, 0, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(J[:, 1], [0, 1, 0, 0, 0, 0], atol=1e-12)
    p = robot.frame_position(q, "ee")
    np.testing.assert_allclose(J[:3, 2], [-(p[1] - q[1]), p[0] - q[0], 0.0], atol=1e-12)
    np.testing.assert_allclose(J[3:, 2], [0, 0, 1], atol=1e-12)


def test_manipulability_matches_numpy(robot: RobotModel, rng: np.random.Generator) -> None:
    for _ in range(20):
        q = random_q(robot, rng)
        for subset in (("Manip",), ("Base", "Manip")):
            J = robot.jacobian(q, "ee", subset)[:3]
            expected = np.sqrt(max(np.linalg.det(J @ J.T), 0.0))
            assert robot.manipulability(q, "ee", subset) == pytest.approx(
                expected, rel=1e-9, abs=1e-14
            )


@pytest.mark.parametrize("subset", [("Manip",), ("Base", "Manip")], ids=["arm", "base+arm"])
def test_manipulability_gradient_matches_finite_differences(
    robot: RobotModel, rng: np.random.Generator, subset: tuple[str, ...]
) -> None:
    dofs = robot.dofs(subset)
    checked = 0
    while checked < 10:
        q = random_q(robot, rng)
        w, grad = robot.manipulability_gradient(q, "ee", dofs)
        if w < 1e-4:  # too near a singularity for finite differences of √det
            continue
        assert w == pytest.approx(robot.manipulability(q, "ee", dofs), rel=1e-9)
        np.testing.assert_allclose(
            grad, fd_gradient(robot, q, "ee", dofs), atol=1e-6 + 1e-5 * abs(w)
        )
        checked += 1


def test_manipulability_is_invariant_to_the_base_pose(
    robot: RobotModel, rng: np.random.Generator
) -> None:
    """Moving or turning the whole robot changes no singular value: w and ∂w/∂(x, y, θ) = 0."""
    q = random_q(robot, rng)
    w, grad = robot.manipulability_gradient(q, "ee", ("Base", "Manip"))
    moved = q.copy()
    moved[:3] = [3.0, -2.0, 1.0]
    assert robot.manipulability(moved, "ee", ("Base", "Manip")) == pytest.approx(w, rel=1e-9)
    np.testing.assert_allclose(grad[:3], 0.0, atol=1e-12)


def test_gripper_joint_column_for_the_jaw() -> None:
    """SO-100's opening [m] drives the jaw joint; its column matches finite differences."""
    robot = load_robot("so100_rover")
    q = robot.neutral.copy()
    q[robot.gripper.indices[0]] = 0.04
    dofs = robot.dofs("Gripper")
    np.testing.assert_allclose(
        robot.jacobian(q, "jaw", dofs), fd_jacobian(robot, q, "jaw", dofs), atol=2e-6
    )
    # the thesis gripper drives no joint: its column is zero
    thesis = load_robot("pioneer2_edubot")
    assert not thesis.jacobian(thesis.neutral, "ee", "Gripper").any()


# -- the pure functions, on random chains ---------------------------------------------


def _random_chain(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random revolute chain: its 6×n world-aligned Jacobian at a point, and the point."""
    r = np.random.default_rng(seed)
    axes = r.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    origins = r.normal(size=(n, 3))
    tip = r.normal(size=3)
    J = np.zeros((6, n))
    J[:3] = np.cross(axes, tip - origins).T
    J[3:] = axes.T
    return J, axes, origins


@settings(max_examples=40)
@given(st.integers(0, 10_000), st.integers(1, 7))
def test_manipulability_is_the_product_of_singular_values(seed: int, n: int) -> None:
    J, _, _ = _random_chain(seed, n)
    s = np.linalg.svd(J[:3], compute_uv=False)
    assert manipulability(J[:3]) == pytest.approx(float(np.prod(s)), rel=1e-8, abs=1e-14)
    w, _ = manipulability_gradient(J, np.triu(np.ones((n, n), dtype=bool)))
    assert w == pytest.approx(float(np.prod(s)), rel=1e-8, abs=1e-14)


def _chain_tip(axes: np.ndarray, origins: np.ndarray, tip: np.ndarray, q: np.ndarray):
    """Rotate joint by joint (base first): the tip and the moved axes/origins."""
    axes, origins, tip = axes.copy(), origins.copy(), tip.copy()
    for k in range(len(q)):
        R = pin.exp3(axes[k] * q[k])
        c = origins[k].copy()
        tip = c + R @ (tip - c)
        for j in range(k + 1, len(q)):
            origins[j] = c + R @ (origins[j] - c)
            axes[j] = R @ axes[j]
    return tip, axes, origins


@settings(max_examples=30)
@given(st.integers(0, 10_000), st.integers(3, 7))
def test_gradient_formula_on_random_revolute_chains(seed: int, n: int) -> None:
    """The analytic gradient against finite differences of a chain built from scratch."""
    r = np.random.default_rng(seed)
    axes0 = r.normal(size=(n, 3))
    axes0 /= np.linalg.norm(axes0, axis=1, keepdims=True)
    origins0 = r.normal(size=(n, 3))
    tip0 = r.normal(size=3)
    q = r.uniform(-1, 1, n)

    def jac(qq: np.ndarray) -> np.ndarray:
        # joint k's placement after joints 0…k-1 have moved (its own angle acts after it)
        tip, axes, origins = _chain_tip(axes0, origins0, tip0, qq)
        J = np.zeros((6, n))
        J[:3] = np.cross(axes, tip - origins).T
        J[3:] = axes.T
        return J

    J = jac(q)
    w, grad = manipulability_gradient(J, np.triu(np.ones((n, n), dtype=bool)))
    fd = np.zeros(n)
    for k in range(n):
        qp, qm = q.copy(), q.copy()
        qp[k] += 1e-6
        qm[k] -= 1e-6
        fd[k] = (manipulability(jac(qp)[:3]) - manipulability(jac(qm)[:3])) / 2e-6
    np.testing.assert_allclose(grad, fd, atol=1e-5 * max(1.0, w))


def test_repeated_requests_at_one_configuration_share_one_pass_and_stay_exact(
    robot: RobotModel, rng: np.random.Generator
) -> None:
    """The per-configuration cache: any order of requests gives a fresh instance's answers."""
    fresh = build_robot(robot.path)
    qs = [random_q(robot, rng) for _ in range(3)]
    for q in [qs[0], qs[1], qs[0], qs[2], qs[2], qs[1]]:
        fk = robot.frame_kinematics(q, "ee")
        position, rotation = robot.frame_pose(q, "ee")  # forward kinematics, never cached
        np.testing.assert_allclose(fk.position, position, atol=1e-12)
        np.testing.assert_allclose(fk.rotation, rotation, atol=1e-12)
        np.testing.assert_allclose(
            robot.jacobian(q, "ee", "Manip"), fk.jacobian[:, robot.dofs("Manip")], atol=0
        )
        np.testing.assert_array_equal(fk.jacobian, fresh.frame_kinematics(q, "ee").jacobian)
        with pytest.raises(ValueError):
            fk.position[0] = 1.0  # the cached pass is read-only: no caller can corrupt it
