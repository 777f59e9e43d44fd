"""The bind-time reach check: the arm's (ρ, z) workspace and where the base can stand."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.binding.binder import bind
from cbdsl.cspace.reach import (
    MAX_SAMPLES,
    WorkspaceProfile,
    check_reach,
    reachable_base_positions,
    target_samples,
)
from cbdsl.errors import BindingError, CheckError
from cbdsl.syntax import parse_policy
from cbdsl.world.targets import BoxTarget, LineTarget, PointTarget, SphereTarget


@given(
    seed=st.integers(0, 2**32 - 1),
    reach=st.floats(0.0, 0.05),
    grow=st.floats(0.0, 0.05),
)
def test_the_profile_holds_every_position_and_its_reach(seed: int, reach: float, grow: float):
    rng = np.random.default_rng(seed)
    p = rng.uniform([-0.5, -0.5, -0.2], [0.5, 0.5, 0.6], size=(200, 3))
    prof = WorkspaceProfile.from_positions(p, reach, grow, grow)
    rho, z = np.hypot(p[:, 0], p[:, 1]), p[:, 2]
    assert prof.contains(rho, z).all()
    # anything within the reach (plus growth) of a position, in ρ or z alone, is in too
    d = reach + grow
    assert prof.contains(rho + 0.999 * d, z).all()
    assert prof.contains(np.maximum(rho - 0.999 * d, 0.0), z).all()
    assert prof.contains(rho, z + 0.999 * d).all()
    lo, hi = prof.heights()
    assert lo <= z.min() - d + 1e-9 and hi >= z.max() + d - 1e-9


def test_the_profile_refuses_what_is_far_from_every_position() -> None:
    p = np.array([[0.3, 0.0, 0.2], [0.0, 0.4, 0.25]])
    prof = WorkspaceProfile.from_positions(p, reach=0.02)
    assert prof.contains(np.array([0.3, 0.4]), np.array([0.2, 0.25])).all()
    assert not prof.contains(np.array([0.1]), np.array([0.2]))[0]
    assert not prof.contains(np.array([0.3]), np.array([0.5]))[0]
    assert not prof.contains(np.array([5.0]), np.array([0.2]))[0]  # off the table
    near, far = prof.radii_at(0.2)
    assert near <= 0.28 and 0.32 <= far < 0.36
    assert prof.radii_at(3.0) is None


def test_target_samples_cover_each_kind() -> None:
    line = LineTarget(line=((0.0, 0.0, 0.2), (1.0, 0.0, 0.2)))
    s = target_samples(line)
    assert np.allclose(s[0], (0, 0, 0.2)) and np.allclose(s[-1], (1, 0, 0.2)) and len(s) == 101
    long = LineTarget(line=((0.0, 0.0, 0.2), (100.0, 0.0, 0.2)))
    assert len(target_samples(long)) == MAX_SAMPLES
    assert target_samples(PointTarget(point=(1.0, 2.0, 3.0))).tolist() == [[1.0, 2.0, 3.0]]
    box = target_samples(BoxTarget(box=((0.0, 0.0, 0.0), (0.5, 0.2, 0.1))))
    assert (box >= 0).all() and (box <= [0.5, 0.2, 0.1]).all() and len(box) == 8**3
    ball = SphereTarget(sphere=(1.0, 1.0, 1.0), radius=0.1)
    inside = target_samples(ball)
    assert np.allclose(inside[0], ball.centre)
    assert (np.linalg.norm(inside - ball.centre, axis=1) <= 0.1 + 1e-12).all()


def test_the_base_stands_only_where_it_can_drive_to() -> None:
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[5, :] = True  # a wall across the grid
    centres = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0), indexing="ij"), axis=-1)
    left = reachable_base_positions(obstacles, centres, (1, 1))
    assert len(left) == 50 and (left[:, 0] < 5).all()
    right = reachable_base_positions(obstacles, centres, (8, 3))
    assert len(right) == 40 and (right[:, 0] > 5).all()


def test_check_reach_needs_a_base_position_within_the_arm() -> None:
    prof = WorkspaceProfile.from_positions(np.array([[0.4, 0.0, 0.3]]), reach=0.02)
    bases = np.array([[0.0, 0.0], [5.0, 5.0]])
    yes = check_reach(prof, np.array([[5.0, 5.4, 0.3]]), bases, 0.0)
    assert yes.reachable
    no = check_reach(prof, np.array([[2.5, 2.5, 0.3]]), bases, 0.0)
    assert not no.reachable and no.nearest_base == pytest.approx(np.hypot(2.5, 2.5))
    high = check_reach(prof, np.array([[0.4, 0.0, 1.0]]), bases, 0.0)
    assert not high.reachable and high.target_heights == (1.0, 1.0)


# ---------------------------------------------------------------- at binding, on the thesis robot


@pytest.fixture(scope="module")
def pen_world(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("reach") / "pen.toml"
    path.write_text(
        textwrap.dedent(
            """
            description = "a fenced-off pen the base cannot enter"
            [start]
            base = [2.0, 2.0]
            [obstacles.pen]
            box = [[5.0, 5.0], [9.0, 9.0]]
            z = [0.0, 0.15]
            [targets.near]
            point = [2.3, 2.0, 0.3]
            [targets.high]
            point = [2.3, 2.0, 1.5]
            [targets.middle]
            point = [7.0, 7.0, 0.2]
            [targets.edge]
            point = [5.3, 5.3, 0.2]
            [targets.far_line]
            line = [[7.0, 6.5, 0.2], [7.0, 7.5, 0.2]]
            """
        )
    )
    return str(path)


def _bind(world: str, target: str):
    text = f'robot pioneer2_edubot\nworld "{world}"\nmain = H^<Manip>φ({target})\n'
    return bind(parse_policy(text, file="p.cb"))


@pytest.mark.parametrize("target", ["near", "edge"])
def test_targets_within_reach_bind(pen_world: str, target: str) -> None:
    assert _bind(pen_world, target).steps


@pytest.mark.parametrize(
    ("target", "why"),
    [
        ("high", "the hand reaches heights"),
        ("middle", "the nearest place the base can stand is 2.29 m from the target"),
        ("far_line", "the nearest place the base can stand is 1.79 m"),
    ],
)
def test_targets_out_of_reach_fail_at_their_name(pen_world: str, target: str, why: str) -> None:
    with pytest.raises((BindingError, CheckError)) as caught:
        _bind(pen_world, target)
    d = caught.value.diagnostics[0]
    assert f"no arm configuration reaches {target!r} from anywhere the base can go" in d.message
    assert why in d.message
    assert (d.span.line, d.span.column) == (3, 19)
