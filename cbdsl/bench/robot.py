"""Benchmark suite ``robot``: kinematics per call, the manipulability gradient, batch link FK.

Figures (medians over repeats, each repeat timing a burst of calls):

* thesis robot, FK + Jacobian + manipulability in one call (target 20 µs), against
  the bare Pinocchio call plus numpy's ``sqrt(det(J Jᵀ))`` on a ready Pinocchio ``q``
  (the floor our control-coordinate layer adds to);
* its analytic manipulability gradient (target 50 µs), against the central
  finite-difference gradient (2n manipulability evaluations) in the same run;
* the same two for Tiago's 7-DoF arm, for scale (no target);
* batch link FK over the thesis arm's full 32×16×16×16×8 grid (1,048,576
  configurations; target 1 s), against a per-configuration Pinocchio loop
  extrapolated from a sample.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from cbdsl.bench.record import BenchRecord

__all__ = ["run"]


def _per_call(fn: Callable[[], object], burst: int, repeats: int) -> float:
    """Median seconds per call, timing ``burst`` calls at a time, after a warm-up burst."""
    for _ in range(burst):
        fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(burst):
            fn()
        samples.append((time.perf_counter() - t0) / burst)
    return statistics.median(samples)


def _fd_gradient(robot, q: np.ndarray, dofs: np.ndarray, h: float = 1e-6) -> np.ndarray:
    grad = np.empty(len(dofs))
    for c, k in enumerate(dofs):
        qp, qm = q.copy(), q.copy()
        qp[k] += h
        qm[k] -= h
        grad[c] = (robot.manipulability(qp, "ee", dofs) - robot.manipulability(qm, "ee", dofs)) / (
            2 * h
        )
    return grad


def _kinematics_records(name: str, burst: int, repeats: int, targets: bool) -> list[BenchRecord]:
    import pinocchio as pin

    from cbdsl.robot import load_robot, manipulability

    robot = load_robot(name)
    q = robot.neutral.copy()
    dofs = robot.dofs("Manip")
    fid = robot.frame_id("ee")

    def ours() -> float:
        fk = robot.frame_kinematics(q, "ee", dofs)
        return manipulability(fk.jacobian[:3])

    model = robot.pinocchio_model
    data = model.createData()
    q_pin = robot.to_pinocchio(q)
    v_idx = robot.coords.joint_v[: len(dofs)]

    def bare() -> float:
        J = pin.computeFrameJacobian(model, data, q_pin, fid, pin.LOCAL_WORLD_ALIGNED)
        Jv = J[:3, v_idx]
        return float(np.sqrt(np.linalg.det(Jv @ Jv.T)))

    def gradient() -> object:
        return robot.manipulability_gradient(q, "ee", dofs)

    def fd() -> object:
        return _fd_gradient(robot, q, dofs)

    us = 1e6
    t_ours = _per_call(ours, burst, repeats) * us
    t_bare = _per_call(bare, burst, repeats) * us
    t_grad = _per_call(gradient, burst, repeats) * us
    t_fd = _per_call(fd, max(burst // 10, 1), repeats) * us
    return [
        BenchRecord.compare(
            f"robot.{name}.fk_jacobian_manipulability",
            t_ours,
            "µs",
            target=20.0 if targets else None,
            reference="pinocchio computeFrameJacobian + numpy det",
            reference_value=t_bare,
        ),
        BenchRecord.compare(
            f"robot.{name}.manipulability_gradient",
            t_grad,
            "µs",
            target=50.0 if targets else None,
            reference="central finite differences",
            reference_value=t_fd,
        ),
    ]


def _batch_records(quick: bool) -> list[BenchRecord]:
    import pinocchio as pin

    from cbdsl.robot import load_robot

    robot = load_robot("pioneer2_edubot")
    spec = robot.manip.grid_spec()
    axes = [
        spec.lower[d] + (np.arange(c) + 0.5) * spec.spacing[d] for d, c in enumerate(spec.cells)
    ]
    Q = np.ascontiguousarray(
        np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, spec.ndim)
    )
    if quick:
        Q = Q[::8]
    out = np.empty((len(Q), robot.chain.n_points, 3))
    robot.link_points_batch(Q[:64])  # compile or load the cached kernel
    times = []
    for _ in range(2 if quick else 5):
        t0 = time.perf_counter()
        robot.link_points_batch(Q, out=out)
        times.append(time.perf_counter() - t0)
    t_batch = statistics.median(times)

    model, data = robot.pinocchio_model, robot.pinocchio_model.createData()
    fids = [robot.frame_id(n) for n in robot.chain.point_names]
    sample = Q[:: max(len(Q) // (500 if quick else 2000), 1)]
    q_pins = [robot.to_pinocchio(robot.configuration(arm=row)) for row in sample]
    t0 = time.perf_counter()
    for q_pin in q_pins:
        pin.forwardKinematics(model, data, q_pin)
        for fid in fids:
            pin.updateFramePlacement(model, data, fid)
    t_pin = (time.perf_counter() - t0) / len(q_pins) * len(Q)
    label = "131k" if quick else "1M"
    return [
        BenchRecord.compare(
            f"robot.pioneer2_edubot.link_points_batch_{label}",
            t_batch,
            "s",
            target=None if quick else 1.0,
            reference="pinocchio loop (extrapolated)",
            reference_value=t_pin,
        ),
        BenchRecord.compare(
            "robot.pioneer2_edubot.link_points_batch_rate",
            len(Q) / t_batch / 1e6,
            "M configs/s",
        ),
    ]


def run(quick: bool) -> list[BenchRecord]:
    """The suite's records; ``quick`` shortens the bursts and subsamples the batch grid."""
    burst, repeats = (200, 5) if quick else (2000, 15)
    records = _kinematics_records("pioneer2_edubot", burst, repeats, targets=True)
    records += _kinematics_records("tiago", burst, repeats, targets=False)
    records += _batch_records(quick)
    return records
