"""Drawing one run's faults from a perturbation spec, deterministically.

:func:`draw_faults` is a pure function of the spec, the seed and the run's
key (robot and world): every fault of the spec draws from its own NumPy
generator, seeded by ``SeedSequence(seed, spawn_key=(key…, kind, index))``, so
the same seed gives the same faults on any machine, in any worker, and adding
a fault to a spec leaves the others' draws as they were. The subject-to mode is
not part of the key: runs of one seed in different modes meet the same faults
(a paired comparison).

The result, :class:`DrawnFaults`, holds the simulator's own
:class:`~cbdsl.world.perturbations.PerturbationSpec` (the model ``cbdsl run``'s
fault options build), the start-pose offset, and the drawn values as the
columns ``sweep.csv`` records (:func:`fault_columns`).
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
from pydantic import BaseModel, ConfigDict

from cbdsl.errors import UsageError
from cbdsl.sweep.spec import Knock, ObjectShift, PerturbSpec
from cbdsl.world.perturbations import (
    BaseImpulse,
    JointDisplacement,
    ObjectMove,
    Perturbation,
    PerturbationSpec,
    Saturation,
    SensorNoise,
)

__all__ = ["DrawContext", "DrawnFaults", "draw_faults", "fault_columns", "size_columns"]

Value = float | str | None


class DrawContext(BaseModel):
    """What the draw needs from the robot and world: the arm's joints, the objects' places."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    joints: tuple[str, ...] = ()
    """The arm's joint names, in order."""
    objects: dict[str, tuple[float, float]] = {}
    """Each object's start position (x, y) [m]."""


class DrawnFaults(BaseModel):
    """One run's faults: what the simulator applies, the start offset, and the values drawn."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    perturbations: PerturbationSpec
    start_offset: tuple[float, float, float]
    """Added to the world's start pose: (dx [m], dy [m], dθ [rad])."""
    values: dict[str, Value]
    """The drawn values by ``sweep.csv`` column (None where a fault did not happen)."""


def fault_columns(spec: PerturbSpec) -> list[str]:
    """The columns of the drawn faults, in order; a function of the spec alone."""
    cols = [f"noise_{n}" for n in ("base_xy_m", "base_theta_rad", "joints_rad", "gripper_m")]
    cols += ["start_dx_m", "start_dy_m", "start_dtheta_rad"]
    for i in range(len(spec.shove)):
        cols += [f"shove{i + 1}_{n}" for n in ("time_s", "impulse_ns", "direction_deg")]
        cols.append(f"shove{i + 1}_angular_nms")
    for i in range(len(spec.knock)):
        cols += [f"knock{i + 1}_{n}" for n in ("time_s", "joint", "delta_rad")]
    for i in range(len(spec.object_move)):
        cols += [f"move{i + 1}_{n}" for n in ("time_s", "distance_m", "direction_deg")]
    for i in range(len(spec.saturate)):
        cols += [f"saturate{i + 1}_{n}" for n in ("time_s", "factor")]
    return cols


def size_columns(spec: PerturbSpec) -> list[tuple[str, str]]:
    """The columns that measure a fault's size, with a label: what success is plotted against."""
    out = [(f"shove{i + 1}_impulse_ns", f"shove {i + 1} [N·s]") for i in range(len(spec.shove))]
    out += [(f"knock{i + 1}_delta_rad", f"|knock {i + 1}| [rad]") for i in range(len(spec.knock))]
    out += [
        (f"move{i + 1}_distance_m", f"{m.object} moved {i + 1} [m]")
        for i, m in enumerate(spec.object_move)
    ]
    out += [
        (f"saturate{i + 1}_factor", f"saturation {i + 1} factor") for i in range(len(spec.saturate))
    ]
    noisy = [
        (f"noise_{n}", f"noise {field} [{unit}] (std)")
        for n, field, unit in (("base_xy_m", "base_xy", "m"), ("joints_rad", "joints", "rad"))
        if getattr(spec.noise, field)[1] > 0
    ]
    return out + noisy


def _key_words(key: tuple[str, ...]) -> tuple[int, ...]:
    digest = hashlib.sha256("\0".join(key).encode()).digest()
    return tuple(int.from_bytes(digest[k : k + 4], "little") for k in range(0, 16, 4))


def _rng(seed: int, key: tuple[str, ...], kind: int, index: int = 0) -> np.random.Generator:
    ss = np.random.SeedSequence(seed, spawn_key=(*_key_words(key), kind, index))
    return np.random.default_rng(ss)


def _uniform(rng: np.random.Generator, span: tuple[float, float]) -> float:
    low, high = span
    return float(low if low == high else rng.uniform(low, high))


def _r(value: float, digits: int = 9) -> float:
    return round(float(value), digits)


def draw_faults(
    spec: PerturbSpec, seed: int, key: tuple[str, ...], context: DrawContext
) -> DrawnFaults:
    """The faults of the run ``key`` (robot, world) with ``seed``, drawn from ``spec``.

    A knock names a joint the arm has and an object move an object the world
    has; otherwise a :class:`~cbdsl.errors.UsageError` lists what there is.
    """
    values: dict[str, Value] = dict.fromkeys(fault_columns(spec))
    rng = _rng(seed, key, 0)
    n = spec.noise
    noise = SensorNoise(
        base_xy=_r(_uniform(rng, n.base_xy)),
        base_theta=_r(_uniform(rng, n.base_theta)),
        joints=_r(_uniform(rng, n.joints)),
        gripper=_r(_uniform(rng, n.gripper)),
    )
    values.update(
        noise_base_xy_m=noise.base_xy,
        noise_base_theta_rad=noise.base_theta,
        noise_joints_rad=noise.joints,
        noise_gripper_m=noise.gripper,
    )
    rng = _rng(seed, key, 1)
    th = spec.start_theta_rad
    offset = (
        _r(_uniform(rng, spec.start.x)),
        _r(_uniform(rng, spec.start.y)),
        _r(_uniform(rng, th)),
    )
    values.update(start_dx_m=offset[0], start_dy_m=offset[1], start_dtheta_rad=offset[2])
    events: list[Perturbation] = []
    for i, s in enumerate(spec.shove):
        rng = _rng(seed, key, 2, i)
        happens, t = rng.random() < s.probability, _r(_uniform(rng, s.time), 6)
        size, angle = _uniform(rng, s.impulse), _uniform(rng, s.direction_deg)
        twist = _r(_uniform(rng, s.angular))
        if not happens:
            continue
        a = math.radians(angle)
        impulse = (_r(size * math.cos(a)), _r(size * math.sin(a)))
        events.append(BaseImpulse(time=t, impulse=impulse, angular_impulse=twist))
        p = f"shove{i + 1}_"
        values.update(
            {
                f"{p}time_s": t,
                f"{p}impulse_ns": _r(size),
                f"{p}direction_deg": _r(angle, 6),
                f"{p}angular_nms": twist,
            }
        )
    for i, k in enumerate(spec.knock):
        events += _knock(k, i, _rng(seed, key, 3, i), context, values)
    for i, m in enumerate(spec.object_move):
        events += _move(m, i, _rng(seed, key, 4, i), context, values)
    for i, sat in enumerate(spec.saturate):
        rng = _rng(seed, key, 5, i)
        happens, t = rng.random() < sat.probability, _r(_uniform(rng, sat.time), 6)
        factor = _r(_uniform(rng, sat.factor))
        if happens:
            events.append(Saturation(time=t, target=sat.target, factor=factor))
            values.update({f"saturate{i + 1}_time_s": t, f"saturate{i + 1}_factor": factor})
    events.sort(key=lambda e: e.time)
    return DrawnFaults(
        perturbations=PerturbationSpec(noise=noise, events=tuple(events)),
        start_offset=offset,
        values=values,
    )


def _knock(
    k: Knock, i: int, rng: np.random.Generator, context: DrawContext, values: dict[str, Value]
) -> list[JointDisplacement]:
    choices = k.joints or context.joints
    unknown = [j for j in k.joints if j not in context.joints]
    if not context.joints or unknown:
        what = unknown[0] if unknown else "a joint"
        raise UsageError(
            f"knock[{i}] names {what!r}, which this robot's arm does not have",
            choices=context.joints,
        )
    happens, t = rng.random() < k.probability, _r(_uniform(rng, k.time), 6)
    joint = choices[int(rng.integers(len(choices)))]
    delta = _r(_uniform(rng, k.delta))
    if not happens:
        return []
    values.update(
        {f"knock{i + 1}_time_s": t, f"knock{i + 1}_joint": joint, f"knock{i + 1}_delta_rad": delta}
    )
    return [JointDisplacement(time=t, joint=joint, delta=delta)]


def _move(
    m: ObjectShift, i: int, rng: np.random.Generator, context: DrawContext, values: dict[str, Value]
) -> list[ObjectMove]:
    if m.object not in context.objects:
        raise UsageError(
            f"object_move[{i}] names {m.object!r}, which this world does not have",
            choices=tuple(context.objects),
        )
    happens, t = rng.random() < m.probability, _r(_uniform(rng, m.time), 6)
    distance, angle = _uniform(rng, m.distance), _uniform(rng, m.direction_deg)
    if not happens:
        return []
    x0, y0 = context.objects[m.object]
    a = math.radians(angle)
    position = (_r(x0 + distance * math.cos(a)), _r(y0 + distance * math.sin(a)))
    p = f"move{i + 1}_"
    values.update(
        {f"{p}time_s": t, f"{p}distance_m": _r(distance), f"{p}direction_deg": _r(angle, 6)}
    )
    return [ObjectMove(time=t, object=m.object, position=position)]
