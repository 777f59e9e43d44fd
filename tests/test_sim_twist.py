"""A differential base takes its own (v, ω) commands too, on both backends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbdsl.sim import KinematicBackend, PymunkBackend
from cbdsl.sim.protocol import Command, CommandError
from cbdsl.sim.sample import sample_spec

BACKENDS = [KinematicBackend, PymunkBackend]


@pytest.mark.parametrize("make", BACKENDS)
def test_v_omega_drives_an_arc(make) -> None:
    backend = make(sample_spec(obstacles=(), objects=()))
    s0 = backend.reset(0)
    backend.apply(Command(base_twist=(0.3, 0.4)))
    s = backend.advance(4.0)
    dtheta = math.remainder(float(s.q_true[2] - s0.q_true[2]), math.tau)
    # after the acceleration ramps, the turn rate is the commanded one
    assert 0.4 * 4.0 - 0.6 < dtheta < 0.4 * 4.0 + 1e-6
    v = np.hypot(*s.qd[:2])
    assert v == pytest.approx(0.3, abs=0.01) and s.qd[2] == pytest.approx(0.4, abs=0.01)
    # moving forward: the velocity is along the heading (no slip)
    heading = np.array([math.cos(s.q_true[2]), math.sin(s.q_true[2])])
    assert s.qd[:2] @ heading == pytest.approx(v, abs=1e-3)


@pytest.mark.parametrize("make", BACKENDS)
def test_v_omega_respects_the_wheel_limit(make) -> None:
    spec = sample_spec(obstacles=(), objects=())
    backend = make(spec)
    backend.reset(0)
    backend.apply(Command(base_twist=(10.0, 0.0)))
    s = backend.advance(6.0)
    assert np.hypot(*s.qd[:2]) <= spec.base.max_wheel_speed + 1e-9


def test_v_omega_commands_are_checked() -> None:
    backend = KinematicBackend(sample_spec(obstacles=(), objects=()))
    backend.reset(0)
    with pytest.raises(CommandError):
        backend.apply(Command(base_twist=(0.1, 0.0), base_velocity=(0.1, 0.0, 0.0)))
    with pytest.raises(CommandError):
        backend.apply(Command(base_twist=(0.1,)))
