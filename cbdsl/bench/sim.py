"""Benchmark suite ``sim``: what one control period of the simulator costs.

The scheduler's budget for a whole control tick is 250 µs (median); the
backend may take at most 20 % of it, 50 µs. Measured here with the thesis-like
robot of :mod:`cbdsl.sim.sample` (Pioneer2-like base, five-joint arm, gripper)
among the sample world's obstacles, at dt = 5 ms:

* ``sim.<backend>.period_50ms``: one ``apply`` + ``advance(0.05)`` (10 physics
  steps) with the base driving a circle on the open floor and every arm joint
  moving; median and p95 [µs], and the fraction of the 250 µs tick. No
  obstacle is within the arm's reach, so its geometry is skipped.
* ``…period_50ms_near_obstacles``: the same circle passing under the shelf:
  the arm's kinematics and capsule test run every step (the worst case).
* ``…period_50ms_arm_still``: the same with the arm still (its geometry cached).
* ``…period_20ms``: a 20 ms control period (4 steps).
* ``…period_50ms_dt10ms``: a 50 ms period at dt = 10 ms (5 steps).
* ``…in_contact``: the base pushing into a wall (contacts being resolved).
* ``…realtime``: simulated seconds per wall-clock second.
* ``sim.sample_arm_fk``: one call of the sample arm's ``link_segments``, the
  robot model's share of every step near obstacles.

The reference, measured in the same run, is bare pymunk: ten ``space.step``
calls on a space holding the same base, servo joints and walls, with nothing
of ours around it. Its ratio says what our drive, arm, gripper, fault and
state code adds on top of the physics.
"""

from __future__ import annotations

import math
import statistics
import time

from cbdsl.bench.record import BenchRecord, percentile, time_calls

__all__ = ["TICK_BUDGET_US", "run"]

#: A whole control tick's median budget [µs]; the backend's share is 20 % of it.
TICK_BUDGET_US = 250.0
_SHARE = 0.2


def _circle_commands(n: int, period: float, arm: bool) -> list:
    from cbdsl.sim import Command

    out = []
    for k in range(n):
        t = k * period
        base = (0.4 * math.cos(0.5 * t), 0.4 * math.sin(0.5 * t), 0.0)
        rates = [0.3 * math.sin(t + j) for j in range(5)] if arm else None
        out.append(Command(base_velocity=base, arm_velocity=rates))
    return out


#: Where the circle starts: on the open floor, or passing under the shelf (x 2–3, y 7.6–8).
_OPEN, _NEAR = (2.0, 2.0, 0.0), (2.5, 7.0, 0.0)


def _period_samples(
    name: str, period: float, n: int, arm: bool, dt: float = 0.005, start: tuple = _OPEN
) -> list[float]:
    """Wall-clock seconds of each of ``n`` control periods (apply + advance)."""
    from cbdsl.sim import make_backend
    from cbdsl.sim.sample import sample_spec

    backend = make_backend(name, sample_spec(start_pose=start, dt=dt))
    commands = iter(_circle_commands(n + 5, period, arm))

    def one() -> None:
        backend.apply(next(commands))
        backend.advance(period)

    return time_calls(one, repeats=n, warmup=5)


def _contact_samples(name: str, n: int) -> list[float]:
    from cbdsl.sim import Command, make_backend
    from cbdsl.sim.sample import sample_spec

    backend = make_backend(name, sample_spec(start_pose=(0.4, 5.0, math.pi)))
    backend.apply(Command(base_velocity=(-0.75, -0.2, 0.0)))  # into the west wall, sliding
    backend.advance(1.0)
    return time_calls(lambda: backend.advance(0.05), repeats=n, warmup=2)


def _bare_pymunk_samples(n: int, steps: int, dt: float) -> list[float]:
    """The reference: ``steps`` pymunk steps of the same bodies, joints and walls, nothing else."""
    import pymunk

    from cbdsl.sim.sample import sample_spec

    spec = sample_spec(start_pose=(2.0, 2.0, 0.0))
    base = spec.base
    assert base is not None and base.footprint_radius is not None
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.collision_slop = 2e-4
    body = pymunk.Body(base.mass, base.moment)
    body.position = (2.0, 2.0)
    shape = pymunk.Circle(body, base.footprint_radius)
    servo = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    pivot = pymunk.PivotJoint(servo, body, (0.0, 0.0), (0.0, 0.0))
    pivot.max_bias, pivot.max_force = 0.0, base.max_force
    gear = pymunk.GearJoint(servo, body, 0.0, 1.0)
    gear.max_bias, gear.max_force = 0.0, base.max_torque
    space.add(body, shape, servo, pivot, gear)
    for _, piece in spec.base_walls:
        space.add(pymunk.Poly(space.static_body, list(piece)))
    servo.velocity = (0.3, 0.1)

    def one() -> None:
        for _ in range(steps):
            space.step(dt)

    return time_calls(one, repeats=n, warmup=5)


def _us(samples: list[float]) -> tuple[float, float]:
    return statistics.median(samples) * 1e6, percentile(samples, 95) * 1e6


def run(quick: bool) -> list[BenchRecord]:
    """The suite's figures; ``quick`` takes a few seconds, the full run under a minute."""
    n = 300 if quick else 3000
    target = _SHARE * TICK_BUDGET_US
    records: list[BenchRecord] = []
    bare50, _ = _us(_bare_pymunk_samples(n, 10, 0.005))
    bare20, _ = _us(_bare_pymunk_samples(n, 4, 0.005))
    ref = "bare pymunk steps"
    for name in ("pymunk", "kinematic"):
        median, p95 = _us(_period_samples(name, 0.05, n, True))
        near, near95 = _us(_period_samples(name, 0.05, n, True, start=_NEAR))
        still, _ = _us(_period_samples(name, 0.05, n, False))
        short, _ = _us(_period_samples(name, 0.02, n, True))
        coarse, _ = _us(_period_samples(name, 0.05, n, True, dt=0.01))
        contact, _ = _us(_contact_samples(name, n // 3))
        prefix = f"sim.{name}"
        records += [
            BenchRecord.compare(
                f"{prefix}.period_50ms",
                median,
                "µs",
                target=target,
                reference=ref,
                reference_value=bare50,
            ),
            BenchRecord.compare(f"{prefix}.period_50ms_p95", p95, "µs"),
            BenchRecord.compare(
                f"{prefix}.period_50ms_near_obstacles",
                near,
                "µs",
                target=target,
                reference=ref,
                reference_value=bare50,
            ),
            BenchRecord.compare(f"{prefix}.period_50ms_near_obstacles_p95", near95, "µs"),
            BenchRecord.compare(
                f"{prefix}.tick_fraction_50ms", median / TICK_BUDGET_US, "of tick", target=_SHARE
            ),
            BenchRecord.compare(
                f"{prefix}.period_50ms_arm_still",
                still,
                "µs",
                target=target,
                reference=ref,
                reference_value=bare50,
            ),
            BenchRecord.compare(
                f"{prefix}.period_20ms",
                short,
                "µs",
                target=target,
                reference=ref,
                reference_value=bare20,
            ),
            BenchRecord.compare(f"{prefix}.period_50ms_dt10ms", coarse, "µs", target=target),
            BenchRecord.compare(f"{prefix}.period_50ms_in_contact", contact, "µs", target=target),
            BenchRecord.compare(f"{prefix}.realtime", 0.05 / (median * 1e-6), "sim s per s"),
        ]
    records.append(_wall_clock_run())
    records.append(BenchRecord.compare("sim.sample_arm_fk", _fk_call_us(n), "µs"))
    return records


def _fk_call_us(n: int) -> float:
    """One call of the sample arm's ``link_segments`` [µs]: the robot's share of a step."""
    import numpy as np

    from cbdsl.sim.sample import five_joint_arm

    arm = five_joint_arm()
    q, pose = np.array(arm.middle), np.zeros(3)
    return statistics.median(time_calls(lambda: arm.link_segments(q, pose), repeats=n)) * 1e6


def _wall_clock_run() -> BenchRecord:
    """A one-off: 20 simulated seconds of the pymunk backend, timed as a whole [s]."""
    from cbdsl.sim import make_backend
    from cbdsl.sim.sample import sample_spec

    backend = make_backend("pymunk", sample_spec(start_pose=(2.0, 2.0, 0.0)))
    commands = _circle_commands(400, 0.05, True)
    t0 = time.perf_counter()
    for command in commands:
        backend.apply(command)
        backend.advance(0.05)
    return BenchRecord.compare("sim.pymunk.20s_run", time.perf_counter() - t0, "s")
