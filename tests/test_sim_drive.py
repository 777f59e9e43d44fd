"""The drive: the look-ahead tracking law, wheel saturation that keeps curvature, ramps."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.sim.drive import Drive, differential_tracking
from cbdsl.sim.sample import pioneer_base
from cbdsl.sim.spec import HolonomicBaseSpec

speeds = st.floats(-3.0, 3.0)
angles = st.floats(-math.pi, math.pi)
DT = 0.005


@given(vx=speeds, vy=speeds, theta=angles, d=st.floats(0.05, 0.5))
def test_tracking_law_inverts_the_look_ahead_point_kinematics(vx, vy, theta, d) -> None:
    v, w = differential_tracking(vx, vy, theta, d)
    # the point d ahead of the axle moves with ṗ = v·(cos θ, sin θ) + ω·d·(−sin θ, cos θ)
    px = v * math.cos(theta) - w * d * math.sin(theta)
    py = v * math.sin(theta) + w * d * math.cos(theta)
    assert (px, py) == pytest.approx((vx, vy), abs=1e-9)


@given(vx=speeds, vy=speeds, theta=angles)
def test_saturation_keeps_the_wheels_within_limits_and_the_curvature(vx, vy, theta) -> None:
    base = pioneer_base(max_linear_acceleration=1e9, max_angular_acceleration=1e9)
    drive = Drive(base)
    drive.target((vx, vy, 0.0), theta, DT)
    v, _, w = drive.setpoint
    wanted_v, wanted_w = differential_tracking(vx, vy, theta, base.lookahead)
    half = 0.5 * base.wheel_base
    assert max(abs(v - half * w), abs(v + half * w)) <= base.max_wheel_speed + 1e-12
    assert v * wanted_w == pytest.approx(w * wanted_v, abs=1e-9)  # same curvature v/ω
    assert v * wanted_v >= 0 and w * wanted_w >= 0  # same direction
    if max(abs(wanted_v - half * wanted_w), abs(wanted_v + half * wanted_w)) <= 0.75:
        assert (v, w) == pytest.approx((wanted_v, wanted_w))  # untouched within the limits


@given(commands=st.lists(st.tuples(speeds, speeds, angles), min_size=1, max_size=30))
def test_setpoint_changes_within_the_acceleration_limits(commands) -> None:
    base = pioneer_base()
    drive = Drive(base)
    for vx, vy, theta in commands:
        before = drive.setpoint
        drive.target((vx, vy, 0.0), theta, DT)
        after = drive.setpoint
        assert abs(after[0] - before[0]) <= base.max_linear_acceleration * DT + 1e-12
        assert abs(after[2] - before[2]) <= base.max_angular_acceleration * DT + 1e-12


def test_world_twist_points_along_the_heading() -> None:
    drive = Drive(pioneer_base(max_linear_acceleration=1e9, max_angular_acceleration=1e9))
    vx, vy, w = drive.target((0.0, 0.5, 0.0), math.pi / 2, DT)
    assert (vx, vy, w) == pytest.approx((0.0, 0.5, 0.0), abs=1e-12)
    vx, vy, w = drive.target((0.0, 0.5, 0.0), 0.0, DT)  # sideways: turn, do not slide
    assert (vx, vy) == pytest.approx((0.0, 0.0), abs=1e-12) and w > 0


@given(fwd=speeds, left=speeds, turn=st.floats(-5.0, 5.0), theta=angles)
def test_holonomic_limits_keep_the_direction(fwd, left, turn, theta) -> None:
    omni = HolonomicBaseSpec(
        footprint_radius=0.3,
        height=0.3,
        mass=20.0,
        max_velocity=(0.5, 0.4, 1.0),
        max_linear_acceleration=1e9,
        max_angular_acceleration=1e9,
    )
    drive = Drive(omni)
    c, s = math.cos(theta), math.sin(theta)
    world = (c * fwd - s * left, s * fwd + c * left, turn)
    out = drive.target(world, theta, DT)
    b = drive.setpoint
    assert abs(b[0]) <= 0.5 + 1e-12 and abs(b[1]) <= 0.4 + 1e-12 and abs(b[2]) <= 1.0 + 1e-12
    k = b[2] / turn if turn else (b[0] / fwd if fwd else (b[1] / left if left else 1.0))
    assert b == pytest.approx((k * fwd, k * left, k * turn), abs=1e-9)
    assert out[2] == b[2]


def test_saturation_factor_cuts_the_setpoint_at_once() -> None:
    drive = Drive(pioneer_base(max_linear_acceleration=1e9, max_angular_acceleration=1e9))
    drive.target((0.6, 0.0, 0.0), 0.0, DT)
    assert drive.setpoint[0] == pytest.approx(0.6)
    drive.saturate(0.5)
    assert drive.setpoint[0] == pytest.approx(0.375)
    drive.saturate(0.0)
    assert drive.setpoint == (0.0, 0.0, 0.0)
    assert drive.target((0.6, 0.0, 0.0), 0.0, DT) == (0.0, 0.0, 0.0)
