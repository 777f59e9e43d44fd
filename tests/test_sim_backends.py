"""What sets the two backends apart, and where they must agree."""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest

from cbdsl.geometry.polygon import convex_pieces
from cbdsl.sim import (
    BaseImpulse,
    Command,
    EventKind,
    KinematicBackend,
    ObstacleSpec,
    PerturbationSpec,
    PymunkBackend,
    make_backend,
)
from cbdsl.sim.geometry import FootprintWorld, PrismSet
from cbdsl.sim.sample import pioneer_base, sample_obstacles, sample_spec
from cbdsl.sim.spec import GRAVITY

PERIOD = 0.05


def run(backend, command, seconds):
    backend.apply(command)
    return [backend.advance(PERIOD) for _ in range(round(seconds / PERIOD))]


def test_in_free_space_the_backends_agree() -> None:
    spec = sample_spec(obstacles=(), objects=(), start_pose=(3.0, 3.0, 0.4))
    a, b = PymunkBackend(spec), KinematicBackend(spec)
    for k in range(120):
        t = k * PERIOD
        command = Command(
            base_velocity=(0.4 * math.cos(0.5 * t), 0.4 * math.sin(0.5 * t), 0.0),
            arm_velocity=[0.3 * math.sin(t), 0.2, -0.2, 0.1, 0.0],
        )
        for backend in (a, b):
            backend.apply(command)
        sa, sb = a.advance(PERIOD), b.advance(PERIOD)
        np.testing.assert_allclose(sa.q_true, sb.q_true, atol=2e-5)
        np.testing.assert_array_equal(sa.q_true[3:], sb.q_true[3:])  # one arm model


@pytest.mark.parametrize("name", ["pymunk", "kinematic"])
def test_wheel_grip_stops_a_skid_at_the_traction_limit(name: str) -> None:
    shove = PerturbationSpec(events=(BaseImpulse(time=0.0, impulse=(0.0, 18.0)),))
    spec = sample_spec(obstacles=(), objects=(), start_pose=(5.0, 5.0, 0.0), perturbations=shove)
    backend = make_backend(name, spec)
    v0 = backend.advance(spec.dt).qd[1]
    v1 = backend.advance(0.1).qd[1]
    decel = spec.base.traction * GRAVITY  # μ·g [m/s²]
    assert v0 == pytest.approx(2.0 - decel * spec.dt, abs=1e-6)
    assert v1 == pytest.approx(v0 - decel * 0.1, abs=1e-6)


@pytest.mark.parametrize("name", ["pymunk", "kinematic"])
def test_non_convex_obstacle_stops_the_base_in_its_corner(name: str) -> None:
    # the L-shaped wall's inner corner is at (4.2, 4.2); drive into it diagonally
    spec = sample_spec(objects=(), start_pose=(5.2, 5.2, -3 * math.pi / 4))
    backend = make_backend(name, spec)
    wall = next(o for o in sample_obstacles() if o.name == "wall")
    world = FootprintWorld(0.26, np.zeros((0, 2)), [wall.polygon])
    states = run(backend, Command(base_velocity=(-0.5, -0.5, 0.0)), 5.0)
    for s in states:
        assert world.clearances(tuple(s.q_true[:3])) > -2e-3
    assert states[-1].touching == ("wall",)
    assert math.hypot(*states[-1].qd[:2]) < 1e-2
    assert len(convex_pieces(wall.polygon)) > 1  # it really was cut into pieces


def test_pymunk_resolves_the_overlap_of_a_violent_impact() -> None:
    thin = ObstacleSpec(
        name="thin", polygon=((5.0, 0.0), (5.01, 0.0), (5.01, 10.0), (5.0, 10.0)), z_max=1
    )
    shove = PerturbationSpec(events=(BaseImpulse(time=0.0, impulse=(90.0, 0.0)),))  # 10 m/s
    spec = sample_spec(
        obstacles=(thin,), objects=(), start_pose=(4.5, 5.0, 0.0), perturbations=shove
    )
    states = run(PymunkBackend(spec), Command(), 2.0)
    assert max(s.q_true[0] for s in states) + 0.26 < 5.0 + 10.0 * spec.dt  # no tunnelling
    assert states[-1].q_true[0] + 0.26 <= 5.0 + 1e-3  # and pushed back out
    assert states[-1].touching in (("thin",), ())


def test_pymunk_reset_forgets_the_old_world() -> None:
    spec = sample_spec(objects=(), start_pose=(0.5, 5.0, math.pi))
    backend = PymunkBackend(spec)
    run(backend, Command(base_velocity=(-0.5, 0.0, 0.0)), 1.0)
    assert backend.state().touching == ("bounds",)
    first = backend.reset()
    gc.collect()  # the old space is freed, and Chipmunk calls its "separate" handlers
    run(backend, Command(base_velocity=(0.3, 0.0, 0.0)), 1.0)
    assert first.base_contacts == 0
    assert [e.kind for e in backend.events()] == []  # no stale contact_end from the old space


def test_kinematic_base_blocks_before_overlap() -> None:
    spec = sample_spec(
        objects=(), base=pioneer_base(max_wheel_speed=0.75), start_pose=(5.3, 2.3, 0.0)
    )
    backend = KinematicBackend(spec)
    states = run(backend, Command(base_velocity=(0.75, 0.0, 0.0)), 2.0)
    gap = [6.0 - s.q_true[0] - 0.26 for s in states]
    assert min(gap) >= 0.0  # geometric blocking never overlaps
    assert gap[-1] < 1e-3 and states[-1].touching == ("crate",)
    kinds = [e.kind for e in backend.events()]
    assert kinds.count(EventKind.CONTACT_BEGIN) == 1


@pytest.mark.parametrize("name", ["pymunk", "kinematic"])
def test_skipping_arm_tests_in_the_clear_changes_no_result(name: str, monkeypatch) -> None:
    def script(backend):
        rng = np.random.default_rng(3)
        out = []
        for k in range(200):
            moving = k % 40 < 10  # the arm moves now and then, and is still in between
            rates = rng.uniform(-1.0, 1.0, 5) if moving else None
            heading = 0.5 * math.sin(0.05 * k) + math.pi / 2
            velocity = (0.4 * math.cos(heading), 0.4 * math.sin(heading), 0.0)
            backend.apply(Command(base_velocity=velocity, arm_velocity=rates))
            s = backend.advance(PERIOD)
            out.append((s.arm_collisions, s.arm_colliding))
        return out, backend.events()

    spec = sample_spec(objects=(), start_pose=(2.5, 4.8, math.pi / 2))  # heading for the shelf
    skipping = script(make_backend(name, spec))
    monkeypatch.setattr(PrismSet, "clear_radius", lambda *args: -1.0)
    monkeypatch.setattr(PrismSet, "nearest_box", lambda *args: 0.0)
    testing_always = script(make_backend(name, spec))
    assert skipping == testing_always
    assert skipping[0][-1][0] > 0  # the arm did hit the shelf on the way


def test_pymunk_fast_body_calls_change_nothing(monkeypatch) -> None:
    from cbdsl.sim import pymunk_backend

    def trajectory():
        spec = sample_spec(objects=(), start_pose=(1.0, 4.0, 0.3))
        backend = PymunkBackend(spec)
        rows = []
        for k in range(80):
            backend.apply(Command(base_velocity=(-0.6, 0.4 * math.sin(0.1 * k), 0.0)))
            s = backend.advance(PERIOD)
            rows.append(np.concatenate([s.q_true, s.qd]))
        return np.array(rows), backend.events()

    def uses_fast_calls() -> bool:
        io = PymunkBackend(sample_spec())._io
        return io.pose.__func__ is pymunk_backend._BodyIO._pose_fast

    assert uses_fast_calls()
    fast = trajectory()
    monkeypatch.setattr(pymunk_backend, "FAST_BODY_IO", False)
    assert not uses_fast_calls()
    slow = trajectory()
    assert np.array_equal(fast[0], slow[0]) and fast[1] == slow[1]
    assert any(e.kind is EventKind.CONTACT_BEGIN for e in fast[1])  # it hit the west wall
