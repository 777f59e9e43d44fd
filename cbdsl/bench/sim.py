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
* ``sim.bare_pymunk_10_steps``: the reference itself.
* ``sim.sample_arm_fk``: one call of the sample arm's ``link_segments``, the
  robot model's share of every step near obstacles.

The reference, measured in the same run, is bare pymunk: ten (or four)
``space.step`` calls on a space holding the same base, servo joints and walls,
with nothing of ours around it. Its ratio says what our drive, arm, gripper,
fault and state code adds on top of the physics. The machines are shared, so
every case and the reference are sampled in interleaved rounds.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable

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
#: Samples are taken in this many interleaved rounds, so that every case (and the
#: reference) sees the same load on a shared machine.
_ROUNDS = 10

Case = Callable[[], object]


def _period_case(
    name: str, period: float, arm: bool, dt: float = 0.005, start: tuple = _OPEN
) -> Case:
    """One control period (apply + advance) of a backend driving the circle."""
    from cbdsl.sim import make_backend
    from cbdsl.sim.sample import sample_spec

    backend = make_backend(name, sample_spec(start_pose=start, dt=dt))
    commands = _circle_commands(round(20 * math.pi / period), period, arm)  # one lap
    step = [0]

    def one() -> None:
        backend.apply(commands[step[0] % len(commands)])
        backend.advance(period)
        step[0] += 1

    return one


def _contact_case(name: str) -> Case:
    """One 50 ms period of the base pushing into the west wall while sliding along it."""
    from cbdsl.sim import Command, make_backend
    from cbdsl.sim.sample import sample_spec

    backend = make_backend(name, sample_spec(start_pose=(0.4, 9.0, math.pi)))
    backend.apply(Command(base_velocity=(-0.75, -0.2, 0.0)))
    backend.advance(1.0)

    def one() -> None:
        if backend.state().q_true[1] < 1.0:  # slid to the corner: start over
            backend.reset()
            backend.apply(Command(base_velocity=(-0.75, -0.2, 0.0)))
            backend.advance(1.0)
        backend.advance(0.05)

    return one


def _bare_pymunk_case(steps: int, dt: float) -> Case:
    """The reference: ``steps`` pymunk steps of the same bodies, joints and walls, nothing else."""
    import pymunk

    from cbdsl.sim.sample import sample_spec

    spec = sample_spec(start_pose=_OPEN)
    base = spec.base
    assert base is not None and base.footprint_radius is not None
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.collision_slop = 2e-4
    body = pymunk.Body(base.mass, base.moment)
    body.position = _OPEN[:2]
    shape = pymunk.Circle(body, base.footprint_radius)
    servo = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    pivot = pymunk.PivotJoint(servo, body, (0.0, 0.0), (0.0, 0.0))
    pivot.max_bias, pivot.max_force = 0.0, base.max_force
    gear = pymunk.GearJoint(servo, body, 0.0, 1.0)
    gear.max_bias, gear.max_force = 0.0, base.max_torque
    space.add(body, shape, servo, pivot, gear)
    for _, piece in spec.base_walls:
        space.add(pymunk.Poly(space.static_body, list(piece)))
    servo.angular_velocity = 0.5  # a circle, like the backends'
    laps = [0]

    def one() -> None:
        laps[0] += 1
        servo.velocity = (0.4 * math.cos(0.025 * laps[0]), 0.4 * math.sin(0.025 * laps[0]))
        for _ in range(steps):
            space.step(dt)

    return one


def _fk_case() -> Case:
    """One call of the sample arm's ``link_segments``: the robot's share of a step."""
    import numpy as np

    from cbdsl.sim.sample import five_joint_arm

    arm = five_joint_arm()
    q, pose = np.array(arm.middle), np.zeros(3)
    return lambda: arm.link_segments(q, pose)


def _sample(cases: dict[str, Case], n: int) -> dict[str, list[float]]:
    """``n`` timed calls of every case [s], in interleaved rounds."""
    samples: dict[str, list[float]] = {key: [] for key in cases}
    for _ in range(_ROUNDS):
        for key, case in cases.items():
            samples[key] += time_calls(case, repeats=max(1, n // _ROUNDS), warmup=2)
    return samples


def _us(samples: list[float]) -> float:
    return statistics.median(samples) * 1e6


def run(quick: bool) -> list[BenchRecord]:
    """The suite's figures; ``quick`` takes a few seconds, the full run under a minute."""
    n = 300 if quick else 3000
    cases: dict[str, Case] = {"bare50": _bare_pymunk_case(10, 0.005)}
    cases["bare20"] = _bare_pymunk_case(4, 0.005)
    cases["fk"] = _fk_case()
    for name in ("pymunk", "kinematic"):
        cases[f"{name}.period_50ms"] = _period_case(name, 0.05, True)
        cases[f"{name}.near"] = _period_case(name, 0.05, True, start=_NEAR)
        cases[f"{name}.still"] = _period_case(name, 0.05, False)
        cases[f"{name}.period_20ms"] = _period_case(name, 0.02, True)
        cases[f"{name}.dt10ms"] = _period_case(name, 0.05, True, dt=0.01)
        cases[f"{name}.contact"] = _contact_case(name)
    samples = _sample(cases, n)
    bare50, bare20 = _us(samples["bare50"]), _us(samples["bare20"])
    records: list[BenchRecord] = []
    for name in ("pymunk", "kinematic"):
        records += _backend_records(name, samples, bare50, bare20)
    records.append(BenchRecord.compare("sim.bare_pymunk_10_steps", bare50, "µs"))
    records.append(BenchRecord.compare("sim.sample_arm_fk", _us(samples["fk"]), "µs"))
    return records


def _backend_records(
    name: str, samples: dict[str, list[float]], bare50: float, bare20: float
) -> list[BenchRecord]:
    target = _SHARE * TICK_BUDGET_US
    ref = "bare pymunk steps"
    prefix = f"sim.{name}"

    def timed(figure: str, key: str, bare: float | None) -> BenchRecord:
        return BenchRecord.compare(
            f"{prefix}.{figure}",
            _us(samples[f"{name}.{key}"]),
            "µs",
            target=target,
            reference=ref if bare is not None else None,
            reference_value=bare,
        )

    def p95(figure: str, key: str) -> BenchRecord:
        return BenchRecord.compare(
            f"{prefix}.{figure}", percentile(samples[f"{name}.{key}"], 95) * 1e6, "µs"
        )

    main = _us(samples[f"{name}.period_50ms"])
    return [
        timed("period_50ms", "period_50ms", bare50),
        p95("period_50ms_p95", "period_50ms"),
        BenchRecord.compare(
            f"{prefix}.tick_fraction_50ms", main / TICK_BUDGET_US, "of tick", target=_SHARE
        ),
        timed("period_50ms_near_obstacles", "near", bare50),
        p95("period_50ms_near_obstacles_p95", "near"),
        timed("period_50ms_arm_still", "still", bare50),
        timed("period_20ms", "period_20ms", bare20),
        timed("period_50ms_dt10ms", "dt10ms", None),
        timed("period_50ms_in_contact", "contact", None),
        BenchRecord.compare(f"{prefix}.realtime", 0.05 / (main * 1e-6), "sim s per s"),
    ]
