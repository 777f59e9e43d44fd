"""The one protocol suite every simulator backend passes (pymunk and kinematic alike).

Each test runs against both backends through :func:`cbdsl.sim.make_backend`,
driving the thesis-like robot of :mod:`cbdsl.sim.sample` at a 50 ms control
period with 5 ms physics steps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.sim import (
    Backend,
    BaseImpulse,
    Command,
    CommandError,
    EventKind,
    HolonomicBaseSpec,
    JointDisplacement,
    ObjectMove,
    ObjectSpec,
    ObstacleSpec,
    PerturbationSpec,
    Saturation,
    SensorNoise,
    State,
    make_backend,
)
from cbdsl.sim.geometry import FootprintWorld
from cbdsl.sim.sample import five_joint_points, pioneer_base, sample_spec

BACKENDS = ["pymunk", "kinematic"]
PERIOD = 0.05  # [s]
HALF_PI = 0.5 * math.pi


@pytest.fixture(params=BACKENDS)
def backend_name(request: pytest.FixtureRequest) -> str:
    return request.param


def run(backend, command: Command, seconds: float) -> list[State]:
    """Hold ``command`` for ``seconds`` [s]; the state after every control period."""
    backend.apply(command)
    return [backend.advance(PERIOD) for _ in range(round(seconds / PERIOD))]


def open_world(**overrides):
    """The sample robot without obstacles or objects (only the 10 m × 10 m walls)."""
    return sample_spec(**{"obstacles": (), "objects": (), **overrides})


def towards(goal, q, gain=1.0, vmax=0.5):
    """A harmonic-field-like request: straight at ``goal``, proportional, capped [m/s]."""
    d = np.subtract(goal, q[:2])
    n = float(np.linalg.norm(d))
    v = gain * d if gain * n <= vmax else vmax * d / n
    return (float(v[0]), float(v[1]), 0.0)


def wheel_speeds(qd: np.ndarray, theta: float, wheel_base: float) -> tuple[float, float]:
    v = qd[0] * math.cos(theta) + qd[1] * math.sin(theta)
    return v - 0.5 * wheel_base * qd[2], v + 0.5 * wheel_base * qd[2]


# ---------------------------------------------------------------------------- the protocol


def test_backends_satisfy_the_protocol(backend_name: str) -> None:
    backend = make_backend(backend_name, sample_spec())
    assert isinstance(backend, Backend)
    assert backend.dt == 0.005
    assert backend.layout.names == ("x", "y", "theta", "j1", "j2", "j3", "j4", "j5", "gripper")
    state = backend.state()
    assert state.time == 0.0
    np.testing.assert_array_equal(state.q, state.q_true)
    assert tuple(state.q_true[:3]) == (1.0, 1.0, 0.0)
    assert state.gripper_opening == 0.05
    assert state.object("cup").position == pytest.approx((8.0, 7.2, 0.44))
    with pytest.raises(ValueError):
        state.q[0] = 2.0  # snapshots are read-only


def test_advance_runs_whole_physics_steps(backend_name: str) -> None:
    backend = make_backend(backend_name, open_world())
    for _ in range(3):
        backend.advance(PERIOD)
    assert backend.state().time == pytest.approx(0.15)
    backend.advance(0.0123)  # rounds to 2 steps, and the remainder carries over
    assert backend.state().time == pytest.approx(0.16)
    backend.advance(0.0127)
    assert backend.state().time == pytest.approx(0.175)


def test_events_are_drained(backend_name: str) -> None:
    backend = make_backend(backend_name, open_world(start_pose=(0.5, 5.0, math.pi)))
    run(backend, Command(base_velocity=(-0.5, 0.0, 0.0)), 1.5)
    first = backend.events()
    assert any(e.kind is EventKind.CONTACT_BEGIN and e.subject == "bounds" for e in first)
    assert backend.events() == []


@pytest.mark.parametrize(
    "command",
    [
        Command(base_velocity=(1.0, 2.0)),
        Command(base_velocity=(math.nan, 0.0, 0.0)),
        Command(arm_velocity=[0.0, 0.0]),
        Command(arm_velocity=[0.0, 0.0, math.inf, 0.0, 0.0]),
        Command(gripper=math.nan),
    ],
    ids=["base-length", "base-nan", "arm-length", "arm-inf", "gripper-nan"],
)
def test_malformed_commands_are_refused(backend_name: str, command: Command) -> None:
    backend = make_backend(backend_name, sample_spec())
    with pytest.raises(CommandError):
        backend.apply(command)
    with pytest.raises(CommandError):
        backend.advance(-0.1)


def test_commands_for_missing_resources_are_refused(backend_name: str) -> None:
    fixed_arm = sample_spec(base=None, gripper=None, objects=(), start_pose=(5.0, 5.0, 0.0))
    backend = make_backend(backend_name, fixed_arm)
    assert backend.layout.names == ("j1", "j2", "j3", "j4", "j5")
    with pytest.raises(CommandError, match="no base"):
        backend.apply(Command(base_velocity=(0.1, 0.0, 0.0)))
    with pytest.raises(CommandError, match="no gripper"):
        backend.apply(Command(gripper=0.0))
    states = run(backend, Command(arm_velocity=[0.5, 0, 0, 0, 0]), 0.5)
    assert states[-1].q_true[0] == pytest.approx(HALF_PI + 0.25)


# ---------------------------------------------------------------------------- the base


def test_base_drives_where_commanded(backend_name: str) -> None:
    backend = make_backend(backend_name, open_world(start_pose=(2.0, 5.0, 0.0)))
    states = run(backend, Command(base_velocity=(0.3, 0.0, 0.0)), 3.0)
    x, y, theta = states[-1].q_true[:3]
    ramp = 0.3 / 1.0  # time to reach 0.3 m/s at 1 m/s² [s]
    assert x - 2.0 == pytest.approx(0.3 * 3.0 - 0.5 * 0.3 * ramp, abs=2e-3)
    assert abs(y - 5.0) < 1e-6 and abs(theta) < 1e-6
    assert states[-1].qd[0] == pytest.approx(0.3, abs=1e-6)


def test_base_respects_wheel_speed_and_acceleration_limits(backend_name: str) -> None:
    spec = open_world(start_pose=(5.0, 5.0, 0.3))
    backend = make_backend(backend_name, spec)
    states = run(backend, Command(base_velocity=(-4.0, 3.0, 0.0)), 4.0)
    speeds = []
    for s in states:
        left, right = wheel_speeds(s.qd, s.q_true[2], spec.base.wheel_base)
        assert max(abs(left), abs(right)) <= 0.75 + 1e-6
        speeds.append(math.hypot(s.qd[0], s.qd[1]))
    assert max(speeds) == pytest.approx(0.75, abs=1e-3)  # a straight run reaches the limit
    assert max(np.diff([0.0, *speeds])) <= 1.0 * PERIOD + 1e-6  # 1 m/s² at most


def test_holonomic_base_takes_the_velocity_directly(backend_name: str) -> None:
    omni = HolonomicBaseSpec(
        footprint_radius=0.3,
        height=0.3,
        mass=20.0,
        max_velocity=(0.5, 0.4, 1.0),
        max_linear_acceleration=2.0,
        max_angular_acceleration=4.0,
    )
    backend = make_backend(backend_name, open_world(base=omni, start_pose=(5.0, 5.0, 0.0)))
    states = run(backend, Command(base_velocity=(0.2, -0.3, 0.5)), 2.0)
    np.testing.assert_allclose(states[-1].qd[:3], (0.2, -0.3, 0.5), atol=1e-6)
    # too fast sideways: scaled down as a whole, keeping the direction, to the 0.4 m/s limit
    backend.reset()
    states = run(backend, Command(base_velocity=(1.0, 1.6, 0.0)), 2.0)
    np.testing.assert_allclose(states[-1].qd[:3], (0.25, 0.4, 0.0), atol=1e-6)
    backend.reset()
    states = run(backend, Command(base_velocity=(0.0, 0.0, 3.0)), 2.0)
    np.testing.assert_allclose(states[-1].qd[:3], (0.0, 0.0, 1.0), atol=1e-6)


@pytest.mark.parametrize("heading", [0.0, math.pi, HALF_PI, -2.5])
def test_tracking_law_converges_onto_a_point(backend_name: str, heading: float) -> None:
    goal = (3.5, 3.0)
    backend = make_backend(backend_name, open_world(start_pose=(2.0, 2.0, heading)))
    state = backend.state()
    for _ in range(300):
        backend.apply(Command(base_velocity=towards(goal, state.q_true)))
        state = backend.advance(PERIOD)
    assert math.dist(state.q_true[:2], goal) < 1e-3


def test_tracking_law_follows_a_circle(backend_name: str) -> None:
    centre, radius = np.array([5.0, 5.0]), 1.0
    backend = make_backend(backend_name, open_world(start_pose=(5.0, 4.0, 0.0)))
    state = backend.state()
    errors = []
    for _ in range(600):
        r = state.q_true[:2] - centre
        dist = float(np.linalg.norm(r))
        out = r / dist
        v = 0.3 * np.array([-out[1], out[0]]) + 2.0 * (radius - dist) * out
        backend.apply(Command(base_velocity=(v[0], v[1], 0.0)))
        state = backend.advance(PERIOD)
        errors.append(abs(math.dist(state.q_true[:2], centre) - radius))
    assert max(errors[200:]) < 0.03  # the centre lags the look-ahead point by a little
    assert state.q_true[2] != pytest.approx(0.0, abs=0.5)  # and it went round


@pytest.mark.parametrize("target", ["bounds", "crate"])
def test_base_stops_against_a_wall_and_counts_the_contact(backend_name: str, target: str) -> None:
    if target == "bounds":
        start, velocity, clearance = (1.0, 5.0, math.pi), (-0.75, 0.0, 0.0), lambda q: q[0] - 0.26
    else:  # the crate spans x 6.0–6.6, y 2.0–2.6
        start, velocity, clearance = (5.0, 2.3, 0.0), (0.75, 0.0, 0.0), lambda q: 6.0 - q[0] - 0.26
    backend = make_backend(backend_name, sample_spec(start_pose=start))
    states = run(backend, Command(base_velocity=velocity), 4.0)
    last = states[-1]
    assert min(clearance(s.q_true) for s in states) > -2e-3  # never through it
    assert clearance(last.q_true) < 2e-3 and abs(last.qd[0]) < 1e-2  # stopped at it
    assert last.base_contacts >= 1 and target in last.touching
    begins = [e for e in backend.events() if e.kind is EventKind.CONTACT_BEGIN]
    assert begins and begins[0].subject == target


def test_a_polygonal_base_turning_into_a_wall_never_overlaps_it(backend_name: str) -> None:
    square = ((-0.25, -0.2), (0.25, -0.2), (0.25, 0.2), (-0.25, 0.2))
    base = pioneer_base(footprint_radius=None, footprint_polygon=square)
    spec = sample_spec(base=base, objects=(), start_pose=(5.0, 2.3, 0.0))  # the crate at x = 6
    backend = make_backend(backend_name, spec)
    walls = FootprintWorld.of(base, [p for _, p in spec.base_walls])
    states = []
    for k in range(80):  # weaving towards the crate, so the square turns as it arrives
        backend.apply(Command(base_velocity=(0.6, 0.5 * math.sin(0.3 * k), 0.0)))
        states.append(backend.advance(PERIOD))
    assert min(walls.clearances(tuple(s.q_true[:3])) for s in states) > -2e-3
    assert "crate" in states[-1].touching and states[-1].base_contacts >= 1


def test_base_slides_along_a_wall_it_is_driven_into(backend_name: str) -> None:
    backend = make_backend(backend_name, open_world(start_pose=(0.5, 2.0, math.pi)))
    states = run(backend, Command(base_velocity=(-0.5, 0.5, 0.0)), 6.0)
    assert states[-1].q_true[0] == pytest.approx(0.26, abs=2e-3)
    assert states[-1].q_true[1] > 3.0  # it made progress along the wall


# ---------------------------------------------------------------------------- the arm


def test_arm_respects_velocity_and_position_limits(backend_name: str) -> None:
    backend = make_backend(backend_name, open_world())
    start = backend.state().q_true[3:8].copy()
    first = run(backend, Command(arm_velocity=[5.0, -5.0, 0.3, 0.0, 5.0]), PERIOD)[-1]
    np.testing.assert_allclose(first.q_true[3:8] - start, [0.05, -0.05, 0.015, 0, 0.05])
    np.testing.assert_allclose(first.qd[3:8], [1.0, -1.0, 0.3, 0.0, 1.0])
    last = run(backend, Command(arm_velocity=[5.0, -5.0, 0.3, 0.0, 5.0]), 3.0)[-1]
    np.testing.assert_allclose(
        last.q_true[3:8], [math.pi, 0.0, start[2] + 0.915, start[3], math.pi]
    )
    assert last.qd[3] == 0.0 and last.qd[4] == 0.0  # pinned at the limits


SHELF_REACH = (HALF_PI, HALF_PI, 0.6435, 0.927, HALF_PI)  # hand level at z ≈ 0.575 m


def test_arm_collision_is_caught_when_the_base_carries_the_arm_into_a_shelf(
    backend_name: str,
) -> None:
    # the shelf (x 2–3, y 7.6–8.0, z 0.55–0.60) is above the base: only the arm can hit it
    spec = sample_spec(start_pose=(2.5, 6.8, HALF_PI), start_arm=SHELF_REACH)
    backend = make_backend(backend_name, spec)
    assert backend.state().arm_collisions == 0
    states = run(backend, Command(base_velocity=(0.0, 0.3, 0.0)), 2.5)
    hit = next(s for s in states if s.arm_collisions)
    assert "shelf" in hit.arm_colliding and hit.base_contacts == 0
    np.testing.assert_array_equal(hit.q_true[3:8], SHELF_REACH)  # the arm never moved
    hand = five_joint_points(np.array(SHELF_REACH), hit.q_true[:3])[-1]
    assert 7.6 - 0.015 - 0.02 <= hand[1] <= 7.6 + 0.02  # caught as the hand reached y = 7.6
    events = [e for e in backend.events() if e.kind is EventKind.ARM_COLLISION_BEGIN]
    assert {e.subject for e in events} == {"shelf"}


def test_arm_collision_by_its_own_motion_begins_and_ends(backend_name: str) -> None:
    spec = sample_spec(start_pose=(2.5, 7.25, HALF_PI), start_arm=(HALF_PI, 2.2, 0.6435, 0.927, 0))
    backend = make_backend(backend_name, spec)
    run(backend, Command(arm_velocity=[0.0, -0.5, 0.0, 0.0, 0.0]), 1.5)  # reach out under it
    run(backend, Command(arm_velocity=[0.0, 0.5, 0.0, 0.0, 0.0]), 1.5)  # and back
    kinds = [e.kind for e in backend.events() if e.subject == "shelf"]
    assert EventKind.ARM_COLLISION_BEGIN in kinds and kinds[-1] is EventKind.ARM_COLLISION_END
    assert backend.state().arm_colliding == ()


def test_a_knocked_arm_is_tested_at_once(backend_name: str) -> None:
    knock = JointDisplacement(time=0.5, joint="j2", delta=-0.75)
    spec = sample_spec(
        start_pose=(2.5, 7.25, HALF_PI),
        start_arm=(HALF_PI, 2.2, 0.6435, 0.927, 0),
        perturbations=PerturbationSpec(events=(knock,)),
    )
    backend = make_backend(backend_name, spec)
    states = run(backend, Command(base_velocity=(0.0, 0.02, 0.0)), 1.0)  # creeping forward
    assert states[8].arm_collisions == 0 and states[10].arm_colliding == ("shelf",)
    still = make_backend(backend_name, spec)
    assert run(still, Command(), 1.0)[-1].arm_colliding == ("shelf",)  # the base still, too


# ---------------------------------------------------------------------------- gripper and objects


GRASP_ARM = (HALF_PI, 0.4, 0.8, 0.9, HALF_PI)


def grasp_world(backend_name: str, **overrides):
    """The robot at (3, 3) heading +x, with a cup between its open fingers and a tray nearby."""
    pose = np.array([3.0, 3.0, 0.0])
    ee = five_joint_points(np.array(GRASP_ARM), pose)[-1]
    cup = ObjectSpec(name="cup", size=(0.04, 0.04, 0.08), mass=0.1, position=tuple(ee + 0.01))
    tray = ObstacleSpec(
        name="tray",
        polygon=((4.2, 2.8), (4.6, 2.8), (4.6, 3.2), (4.2, 3.2)),
        z_min=0.0,
        z_max=0.1,
    )
    spec = sample_spec(
        start_pose=tuple(pose), start_arm=GRASP_ARM, objects=(cup,), obstacles=(tray,), **overrides
    )
    return make_backend(backend_name, spec), ee


def test_grasp_carry_and_release(backend_name: str) -> None:
    backend, ee = grasp_world(backend_name)
    assert backend.state().object("cup").position == pytest.approx(tuple(ee + 0.01))
    held = run(backend, Command(gripper=0.0), 1.0)[-1]
    assert held.holding == "cup" and held.gripper_opening == pytest.approx(0.04)
    assert not held.closed_on_nothing
    assert [e.kind for e in backend.events()] == [EventKind.GRASP]
    # carried: the cup moves with the base and the arm, keeping its offset from the hand
    backend.apply(Command(base_velocity=(0.3, 0.0, 0.0), arm_velocity=[0.2, 0, 0, 0, 0]))
    backend.advance(2.0)
    last = run(backend, Command(), 1.0)[-1]  # come to rest
    hand = five_joint_points(last.q_true[3:8], last.q_true[:3])[-1]
    assert last.object("cup").held
    assert math.dist(last.object("cup").position, hand) == pytest.approx(math.sqrt(3) * 0.01)
    assert last.q_true[0] > 3.4
    # released: where it is, onto the floor, and it stays there
    released = run(backend, Command(gripper=0.05), 0.5)[-1]
    assert released.holding is None
    x, y, z = released.object("cup").position
    assert z == pytest.approx(0.04)  # resting on the floor
    assert (x, y) == pytest.approx(last.object("cup").position[:2], abs=1e-9)
    assert [e.kind for e in backend.events()] == [EventKind.RELEASE]
    later = run(backend, Command(base_velocity=(-0.3, 0.0, 0.0)), 2.0)[-1]
    assert later.object("cup").position == released.object("cup").position


def test_released_object_rests_on_the_obstacle_below(backend_name: str) -> None:
    backend, _ = grasp_world(backend_name)
    run(backend, Command(gripper=0.0), 1.0)
    # drive until the hand is over the tray (x 4.2–4.6), then let go
    state = backend.state()
    backend.apply(Command(base_velocity=(0.3, 0.0, 0.0)))
    while state.object("cup").position[0] < 4.4:
        state = backend.advance(PERIOD)
    state = run(backend, Command(gripper=0.05), 0.5)[-1]
    assert state.object("cup").position[2] == pytest.approx(0.1 + 0.04)


def test_closing_on_nothing_is_reported(backend_name: str) -> None:
    backend = make_backend(backend_name, sample_spec())
    state = run(backend, Command(gripper=0.0), 1.5)[-1]
    assert state.closed_on_nothing and state.holding is None
    assert state.gripper_opening == 0.0
    assert [e.kind for e in backend.events()] == [EventKind.CLOSED_ON_NOTHING]
    state = run(backend, Command(gripper=0.05), 0.2)[-1]
    assert not state.closed_on_nothing


def test_an_object_too_far_from_the_hand_is_not_grasped(backend_name: str) -> None:
    backend, _ = grasp_world(backend_name)
    run(backend, Command(base_velocity=(-0.2, 0.0, 0.0)), 1.0)  # back off 0.2 m
    state = run(backend, Command(base_velocity=None, gripper=0.0), 1.5)[-1]
    assert state.holding is None and state.closed_on_nothing


def test_a_held_object_adds_its_mass_to_the_base(backend_name: str) -> None:
    shove = PerturbationSpec(events=(BaseImpulse(time=1.0, impulse=(0.0, 18.0)),))
    speeds = {}
    for carrying in (False, True):
        backend, ee = grasp_world(backend_name, perturbations=shove)
        heavy = ObjectSpec(name="cup", size=(0.04, 0.04, 0.08), mass=9.0, position=tuple(ee))
        backend = make_backend(backend_name, backend.spec.model_copy(update={"objects": (heavy,)}))
        run(backend, Command(gripper=0.0 if carrying else None), 1.0)
        assert (backend.state().holding == "cup") is carrying
        speeds[carrying] = backend.advance(0.005).qd[1]  # the step the shove struck in
    assert speeds[False] == pytest.approx(2.0, abs=0.05)  # 18 N·s on 9 kg
    assert speeds[True] == pytest.approx(1.0, abs=0.05)  # on 9 + 9 kg


# ---------------------------------------------------------------------------- faults and noise


def test_impulse_shoves_a_resting_base(backend_name: str) -> None:
    shove = BaseImpulse(time=0.5, impulse=(0.0, 18.0))  # 2 m/s sideways on 9 kg
    spec = open_world(start_pose=(5.0, 5.0, 0.0), perturbations=PerturbationSpec(events=(shove,)))
    backend = make_backend(backend_name, spec)
    states = run(backend, Command(), 2.0)
    assert states[8].q_true[1] == 5.0  # nothing before 0.5 s
    assert states[-1].q_true[1] > 5.05  # skidded sideways against the wheels' grip
    assert states[-1].qd[1] == pytest.approx(0.0, abs=1e-6)  # and the grip stopped it
    events = [e for e in backend.events() if e.kind is EventKind.PERTURBATION]
    assert [(e.time, e.subject) for e in events] == [(pytest.approx(0.5), "base_impulse")]


def test_joint_displacement_object_move_and_saturation(backend_name: str) -> None:
    faults = (
        JointDisplacement(time=0.2, joint="j2", delta=-0.3),
        JointDisplacement(time=0.3, joint="j1", delta=10.0),  # clamped at the limit
        ObjectMove(time=0.4, object="cup", position=(7.6, 7.1)),
        Saturation(time=0.5, target="base", factor=0.5),
    )
    spec = sample_spec(start_pose=(5.0, 5.0, 0.0), perturbations=PerturbationSpec(events=faults))
    backend = make_backend(backend_name, spec)
    start = backend.state().q_true.copy()
    states = run(backend, Command(base_velocity=(2.0, 0.0, 0.0)), 3.0)
    last = states[-1]
    assert last.q_true[4] == pytest.approx(start[4] - 0.3)
    assert last.q_true[3] == math.pi
    assert last.object("cup").position == pytest.approx((7.6, 7.1, 0.44))  # on the table
    assert max(abs(s.qd[0]) for s in states[12:]) <= 0.375 + 1e-6  # half the wheel speed
    kinds = [e.subject for e in backend.events() if e.kind is EventKind.PERTURBATION]
    assert kinds == ["joint_displacement", "joint_displacement", "object_move", "saturation"]


def test_stalled_drive_stops_the_base(backend_name: str) -> None:
    stall = Saturation(time=1.0, target="all", factor=0.0)
    spec = open_world(start_pose=(5.0, 5.0, 0.0), perturbations=PerturbationSpec(events=(stall,)))
    backend = make_backend(backend_name, spec)
    states = run(backend, Command(base_velocity=(0.5, 0.0, 0.0), arm_velocity=[0.3] * 5), 2.0)
    assert abs(states[-1].qd[0]) < 1e-6 and not np.any(states[-1].qd[3:8])


def test_sensor_noise_perturbs_the_measurement_not_the_truth(backend_name: str) -> None:
    noise = SensorNoise(base_xy=0.01, base_theta=0.02, joints=0.005, gripper=0.001)
    noisy = open_world(start_pose=(5.0, 5.0, 0.0), perturbations=PerturbationSpec(noise=noise))
    a = make_backend(backend_name, noisy)
    b = make_backend(backend_name, open_world(start_pose=(5.0, 5.0, 0.0)))
    command = Command(base_velocity=(0.2, 0.1, 0.0), arm_velocity=[0.1, 0, 0, 0, 0])
    sa, sb = run(a, command, 10.0), run(b, command, 10.0)
    np.testing.assert_array_equal([s.q_true for s in sa], [s.q_true for s in sb])
    errors = np.array([s.q - s.q_true for s in sa])
    expected = [0.01, 0.01, 0.02, *[0.005] * 5, 0.001]
    np.testing.assert_allclose(errors.std(axis=0), expected, rtol=0.2)
    assert all(np.array_equal(s.q, s.q_true) for s in sb)


# ---------------------------------------------------------------------------- determinism


FAULTS = PerturbationSpec(
    noise=SensorNoise(base_xy=0.02, base_theta=0.01, joints=0.01, gripper=0.002),
    events=(
        BaseImpulse(time=0.7, impulse=(4.0, -6.0), angular_impulse=0.5),
        JointDisplacement(time=1.1, joint="j3", delta=0.2),
        Saturation(time=1.5, target="arm", factor=0.5),
        ObjectMove(time=2.0, object="cup", position=(6.3, 2.3)),
    ),
)


def scripted_run(backend, seed: int) -> tuple[list[np.ndarray], list]:
    """A pseudo-random but seeded command script, into the crate and with the gripper."""
    rng = np.random.default_rng(7)
    backend.reset(seed)
    rows = []
    for k in range(60):
        backend.apply(
            Command(
                base_velocity=(0.6, 0.1 * rng.standard_normal(), 0.0),
                arm_velocity=rng.uniform(-1.5, 1.5, 5),
                gripper=0.0 if k > 30 else None,
            )
        )
        s = backend.advance(PERIOD)
        rows.append(np.concatenate([[s.time], s.q, s.q_true, s.qd, [s.base_contacts]]))
    return rows, backend.events()


def test_same_seed_gives_bit_identical_runs(backend_name: str) -> None:
    spec = sample_spec(start_pose=(4.6, 2.3, 0.0), perturbations=FAULTS)
    first, first_events = scripted_run(make_backend(backend_name, spec), seed=11)
    again = make_backend(backend_name, spec)
    second, second_events = scripted_run(again, seed=11)
    third, third_events = scripted_run(again, seed=11)  # reset on a used backend
    assert np.array_equal(np.array(first), np.array(second))
    assert np.array_equal(np.array(first), np.array(third))
    assert first_events == second_events == third_events
    assert any(e.kind is EventKind.CONTACT_BEGIN for e in first_events)  # it hit the crate
    other, _ = scripted_run(again, seed=12)
    assert not np.array_equal(np.array(first), np.array(other))  # the noise differs


# ---------------------------------------------------------------------------- properties


THIN_WALL = ObstacleSpec(
    name="thin", polygon=((5.0, 0.0), (5.01, 0.0), (5.01, 10.0), (5.0, 10.0)), z_max=1.0
)

commands = st.lists(
    st.tuples(
        st.floats(-3.0, 3.0),  # vx [m/s], beyond the limits on purpose
        st.floats(-3.0, 3.0),  # vy
        st.floats(-5.0, 5.0),  # ω
        st.lists(st.floats(-4.0, 4.0), min_size=5, max_size=5),  # joint rates
        st.one_of(st.none(), st.floats(-0.1, 0.2)),  # gripper target (clipped)
        st.integers(1, 8),  # control periods to hold it
    ),
    min_size=1,
    max_size=8,
)
shoves = st.lists(
    st.tuples(st.floats(0.0, 3.0), st.floats(-25.0, 25.0), st.floats(-25.0, 25.0)), max_size=3
)


@pytest.mark.parametrize("name", BACKENDS)
@settings(max_examples=30)
@given(script=commands, pushes=shoves, heading=st.floats(-math.pi, math.pi))
def test_random_commands_stay_finite_and_never_tunnel(name, script, pushes, heading) -> None:
    faults = PerturbationSpec(
        events=tuple(BaseImpulse(time=t, impulse=(jx, jy)) for t, jx, jy in pushes)
    )
    spec = sample_spec(
        obstacles=(THIN_WALL,),
        objects=(),
        start_pose=(4.5, 5.0, heading),
        base=pioneer_base(),
        perturbations=faults,
    )
    backend = make_backend(name, spec)
    for vx, vy, w, rates, grip, periods in script:
        backend.apply(Command(base_velocity=(vx, vy, w), arm_velocity=rates, gripper=grip))
        for _ in range(periods):
            s = backend.advance(PERIOD)
            assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.qd))
            # on its side of the wall, overlapping it by at most one physics step of the
            # fastest shove (pymunk resolves an impact's overlap over the next steps)
            assert s.q_true[0] + 0.26 <= 5.0 + 4.0 * spec.dt
            assert np.all(s.q_true[3:8] >= 0.0) and np.all(s.q_true[3:8] <= math.pi)
            assert 0.0 <= s.gripper_opening <= 0.05
    settled = run(backend, Command(), 1.0)[-1]
    assert settled.q_true[0] + 0.26 <= 5.0 + 1e-3


def test_a_refused_command_changes_nothing(backend_name: str) -> None:
    backend = make_backend(backend_name, open_world(start_pose=(5.0, 5.0, 0.0)))
    backend.apply(Command(base_velocity=(0.3, 0.0, 0.0), arm_velocity=[0.2, 0, 0, 0, 0]))
    with pytest.raises(CommandError):
        backend.apply(Command(base_velocity=(0.0, 0.0, 0.0), arm_velocity=[[0.1] * 5]))
    state = backend.advance(1.0)
    assert state.qd[0] == pytest.approx(0.3) and state.qd[3] == pytest.approx(0.2)
