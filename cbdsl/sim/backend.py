"""What both backends share: the step loop, the arm, the gripper, faults, events and state.

:class:`SimBackend` implements the :class:`~cbdsl.sim.protocol.Backend`
protocol except for the base's physics, which a subclass supplies through six
hooks (``_reset_base``, ``_step_base``, ``_base_pose``, ``_base_twist``,
``_push_base`` and ``_set_payload``). The pymunk backend gives the base
rigid-body dynamics with contacts; the kinematic backend integrates it and
stops it at walls geometrically.

One physics step of ``dt`` [s] runs, in this order:

1. faults due at the step's start time strike (impulse, joint knock, object
   moved, actuator saturation), each reported as a ``perturbation`` event;
2. the base: the :class:`~cbdsl.sim.drive.Drive` turns the held command into
   a target twist at the true heading, and the subclass steps the base towards
   it, reporting contacts as they begin and end;
3. the arm integrates its joint rates within limits;
4. the gripper moves, and grasps, releases or reports closing on nothing;
5. the arm's capsules are tested against every obstacle prism at the base's
   new pose whenever the arm or the base moved (so a link the *base* carries
   into a shelf is caught too), and collisions are reported as they begin
   and end. Tests that cannot find anything are skipped, which changes no
   result: all of them while every obstacle's box is beyond the arm's
   ``reach`` (a bound over all joint angles, when the spec gives one), and,
   while the arm is still, those inside the circle its last clear test allows
   (how far the base can go, turning freely, before a link could reach a box).

The state is read after the last step of :meth:`advance`; measured ``q`` gets
sensor noise then, one draw per reading. Nothing depends on wall-clock time or
on set or dict iteration order, so the same seed and the same calls give
bit-identical results.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from cbdsl.sim.arm import KinematicArm
from cbdsl.sim.drive import Drive, Twist
from cbdsl.sim.faults import FaultSchedule, noise_scales
from cbdsl.sim.geometry import PrismSet
from cbdsl.sim.gripper import Gripper, GripperEvent, ObjectState, place_object
from cbdsl.sim.protocol import (
    Command,
    CommandError,
    EventKind,
    ObjectPose,
    SimEvent,
    State,
)
from cbdsl.sim.spec import (
    BaseImpulse,
    JointDisplacement,
    ObjectMove,
    Perturbation,
    QLayout,
    Saturation,
    SimSpec,
)

__all__ = ["SimBackend", "wrap_angle"]

Pose = tuple[float, float, float]

_GRIPPER_EVENTS = {
    "grasp": EventKind.GRASP,
    "release": EventKind.RELEASE,
    "closed_on_nothing": EventKind.CLOSED_ON_NOTHING,
}


def wrap_angle(theta: float) -> float:
    """``theta`` [rad] wrapped to [−π, π)."""
    return (theta + math.pi) % (2.0 * math.pi) - math.pi


def _numbers(
    values: Sequence[float] | np.ndarray, n: int, what: str, wanted: str
) -> tuple[float, ...]:
    """``values`` as ``n`` finite floats, or a :class:`CommandError` saying what was wanted."""
    try:
        items = values.tolist() if isinstance(values, np.ndarray) else values
        out = tuple(float(v) for v in items)
    except (TypeError, ValueError):
        raise CommandError(f"{what} needs {wanted}, not {values!r}") from None
    if len(out) != n:
        raise CommandError(f"{what} needs {wanted}, not {len(out)} numbers")
    if not all(map(math.isfinite, out)):
        raise CommandError(f"{what} must be finite, not {out}")
    return out


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class SimBackend(ABC):
    """The backend machinery around a base whose physics a subclass provides."""

    #: Short name used by :func:`cbdsl.sim.make_backend` and the benchmarks.
    name: ClassVar[str]

    def __init__(self, spec: SimSpec) -> None:
        self._spec = spec
        self._layout = spec.layout
        self._dt = spec.dt
        self._prisms = PrismSet(
            [o.polygon for o in spec.obstacles],
            [o.z_min for o in spec.obstacles],
            [o.z_max for o in spec.obstacles],
        )
        self._obstacle_names = tuple(o.name for o in spec.obstacles)
        self._noise = noise_scales(spec.perturbations.noise, self._layout)
        self.reset(spec.seed)

    # ------------------------------------------------------------------ protocol

    @property
    def spec(self) -> SimSpec:
        return self._spec

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def layout(self) -> QLayout:
        return self._layout

    def reset(self, seed: int | None = None) -> State:
        spec = self._spec
        self._rng = np.random.default_rng(spec.seed if seed is None else seed)
        self._steps = 0
        self._event_time = 0.0
        self._requested = 0.0
        self._events: list[SimEvent] = []
        self._faults = FaultSchedule(spec.perturbations.events)
        self._base_command: Twist = (0.0, 0.0, 0.0)
        self._base_body = False
        self._touch_count: dict[str, int] = {}
        self._touching_names: tuple[str, ...] = ()
        self._colliding_names: tuple[str, ...] = ()
        self._resting_poses: tuple[ObjectPose, ...] | None = None
        self._base_contacts = 0
        self._drive = Drive(spec.base) if spec.base is not None else None
        self._arm: KinematicArm | None = None
        if spec.arm is not None:
            self._arm = KinematicArm(spec.arm, spec.start_arm or spec.arm.middle)
        self._objects = [
            ObjectState(o, place_object(o, o.position, spec.obstacles)) for o in spec.objects
        ]
        self._gripper: Gripper | None = None
        if spec.gripper is not None:
            opening = spec.start_gripper
            self._gripper = Gripper(
                spec.gripper,
                self._objects,
                spec.obstacles,
                spec.gripper.opening_range[1] if opening is None else opening,
                self._ee_world,
                self._heading,
            )
        self._payload = 0.0
        n_links = len(spec.arm.link_radii) if spec.arm is not None else 0
        self._arm_hits = np.zeros((n_links, len(spec.obstacles)), dtype=np.bool_)
        self._arm_scratch = np.zeros_like(self._arm_hits)
        self._arm_collisions = 0
        self._checked_pose: Pose | None = None
        self._clear: tuple[float, float, float] | None = None
        self._far: tuple[float, float, float] | None = None
        self._reach = spec.arm.reach if spec.arm is not None else None
        self._pose_now: Pose = spec.start_pose
        if spec.base is not None:
            self._reset_base()
            self._pose_now = self._base_pose()
        self._check_arm(force=True)
        self._state = self._read_state()
        return self._state

    def state(self) -> State:
        return self._state

    def apply(self, command: Command) -> None:
        # check the whole command before holding any of it
        base = (0.0, 0.0, 0.0)
        body = False
        if command.base_velocity is not None and command.base_twist is not None:
            raise CommandError("command either base_velocity or base_twist, not both")
        if command.base_velocity is not None:
            if self._spec.base is None:
                raise CommandError("a base velocity was commanded, but the robot has no base")
            vx, vy, w = _numbers(command.base_velocity, 3, "base_velocity", "(vx, vy, ω)")
            base = (vx, vy, w)
        if command.base_twist is not None:
            if self._spec.base is None or self._spec.base.drive != "differential":
                raise CommandError("(v, ω) commands are for a differential base")
            v, w = _numbers(command.base_twist, 2, "base_twist", "(v, ω)")
            base, body = (v, 0.0, w), True
        arm = self._arm
        rates: tuple[float, ...] = ()
        if command.arm_velocity is not None:
            if arm is None:
                raise CommandError("arm joint rates were commanded, but the robot has no arm")
            rates = _numbers(command.arm_velocity, arm.n, "arm_velocity", f"{arm.n} joint rates")
        target = None
        if command.gripper is not None:
            if self._gripper is None:
                raise CommandError("a gripper opening was commanded, but the robot has no gripper")
            (target,) = _numbers((command.gripper,), 1, "gripper", "a target opening [m]")
        self._base_command = base
        self._base_body = body
        if arm is not None:
            arm.command(rates or arm.idle)
        if target is not None and self._gripper is not None:
            self._gripper.command(target)

    def advance(self, duration: float) -> State:
        duration = float(duration)
        if not (math.isfinite(duration) and duration >= 0):
            raise CommandError(f"advance needs a finite duration ≥ 0 [s], not {duration}")
        self._requested += duration
        target = round(self._requested / self._dt)
        if target > self._steps:
            self._run_steps(target - self._steps)
        self._state = self._read_state()
        return self._state

    def events(self) -> list[SimEvent]:
        out, self._events = self._events, []
        return out

    # ------------------------------------------------------------------ base hooks

    @abstractmethod
    def _reset_base(self) -> None:
        """Build the base at the spec's start pose (by :meth:`reset`, when there is a base)."""

    @abstractmethod
    def _step_base(self, target: Twist, dt: float) -> None:
        """Move the base one step towards the world twist ``target``; report contacts."""

    @abstractmethod
    def _base_pose(self) -> Pose:
        """True base pose (x [m], y [m], θ [rad], θ unwrapped)."""

    @abstractmethod
    def _base_twist(self) -> Twist:
        """True base velocity (vx [m/s], vy [m/s], ω [rad/s]), world frame."""

    @abstractmethod
    def _push_base(self, impulse: tuple[float, float], angular: float) -> None:
        """Apply an impulse [N·s] through the base's centre and an angular impulse [N·m·s]."""

    @abstractmethod
    def _set_payload(self, mass: float) -> None:
        """Carry ``mass`` [kg] on top of the base's own."""

    # ------------------------------------------------------------------ for subclasses

    def _contact(self, name: str, change: int) -> None:
        """Count a shape of obstacle ``name`` starting (+1) or ceasing (−1) to touch the base."""
        before = self._touch_count.get(name, 0)
        after = max(before + change, 0)
        self._touch_count[name] = after
        if (before == 0) != (after == 0):
            self._touching_names = tuple(sorted(n for n, c in self._touch_count.items() if c))
        if before == 0 and after > 0:
            self._base_contacts += 1
            self._emit(EventKind.CONTACT_BEGIN, name)
        elif before > 0 and after == 0:
            self._emit(EventKind.CONTACT_END, name)

    def _emit(
        self, kind: EventKind, subject: str, detail: str = "", time: float | None = None
    ) -> None:
        t = self._event_time if time is None else time
        self._events.append(SimEvent(t, kind, subject, detail))

    # ------------------------------------------------------------------ the step

    def _run_steps(self, count: int) -> None:
        """``count`` physics steps (see the module docstring for what one step does)."""
        dt = self._dt
        faults, drive, arm, gripper = self._faults, self._drive, self._arm, self._gripper
        step_base, base_pose = self._step_base, self._base_pose
        check_arm = self._check_arm if arm is not None and self._obstacle_names else None
        for _ in range(count):
            k = self._steps
            self._event_time = (k + 1) * dt
            start = k * dt
            if faults.next_time <= start + 1e-9 * dt:
                for fault in faults.due(start + 1e-9 * dt):
                    self._strike(fault, start)
            if drive is not None:
                step_base(
                    drive.target(self._base_command, self._pose_now[2], dt, body=self._base_body),
                    dt,
                )
                self._pose_now = base_pose()
            moved = arm.step(dt) if arm is not None else False
            if gripper is not None:
                events = gripper.step(dt)
                if events:
                    self._gripper_events(events)
            if check_arm is not None:
                check_arm(moved)
            self._steps = k + 1

    def _gripper_events(self, events: list[GripperEvent]) -> None:
        if events:
            self._resting_poses = None
        for e in events:
            self._emit(_GRIPPER_EVENTS[e.kind], e.subject, e.detail)
        if events and self._spec.base is not None and self._gripper is not None:
            payload = self._gripper.payload if self._gripper.spec.payload_on_base else 0.0
            if payload != self._payload:
                self._payload = payload
                self._set_payload(payload)

    def _check_arm(self, force: bool) -> None:
        """Test the arm's capsules at the current pose (if it or the base moved, or ``force``).

        Two tests are skipped because they cannot find anything: all of them while
        every obstacle is beyond the arm's ``reach`` (whatever the joints do), and,
        while the arm is still, those inside the circle its last clear test allows.
        """
        if self._arm is None or not self._obstacle_names:
            return
        pose = self._pose_now
        if force:
            self._clear = None  # the arm moved: its reach changed
        if not self._colliding_names and self._beyond_reach(pose):
            return
        if not force:
            if pose == self._checked_pose:
                return
            if self._clear is not None:
                cx, cy, radius = self._clear
                if math.hypot(pose[0] - cx, pose[1] - cy) < radius:
                    return  # the base has not left the circle where nothing can be hit
        self._checked_pose = pose
        segments = self._arm.segments()
        hits = self._arm_scratch
        changed = self._prisms.capsule_contacts(
            segments, self._arm.radii, pose, hits, self._arm_hits
        )
        if not force and not self._colliding_names and not changed:
            # the arm is still and clear: find how far the base may go before testing again
            radius = self._prisms.clear_radius(segments, self._arm.radii, pose[0], pose[1])
            self._clear = (pose[0], pose[1], radius) if radius > 0 else None
        if not changed:
            return
        for link, j in zip(*np.nonzero(hits != self._arm_hits), strict=True):
            name, detail = self._obstacle_names[j], f"link {link}"
            if hits[link, j]:
                self._arm_collisions += 1
                self._emit(EventKind.ARM_COLLISION_BEGIN, name, detail)
            else:
                self._emit(EventKind.ARM_COLLISION_END, name, detail)
        self._arm_hits, self._arm_scratch = hits, self._arm_hits
        self._colliding_names = tuple(
            n for j, n in enumerate(self._obstacle_names) if hits[:, j].any()
        )

    def _beyond_reach(self, pose: Pose) -> bool:
        """Whether every obstacle is farther from the base than the arm can ever reach."""
        reach = self._reach
        if reach is None:
            return False
        far = self._far
        if far is not None and math.hypot(pose[0] - far[0], pose[1] - far[1]) < far[2]:
            return True
        margin = self._prisms.nearest_box(pose[0], pose[1]) - reach
        self._far = (pose[0], pose[1], margin) if margin > 0 else None
        return margin > 0

    def _strike(self, fault: Perturbation, time: float) -> None:
        if isinstance(fault, BaseImpulse):
            self._push_base(fault.impulse, fault.angular_impulse)
            detail = f"impulse {fault.impulse} N·s, angular {fault.angular_impulse} N·m·s"
        elif isinstance(fault, JointDisplacement):
            assert self._arm is not None and self._spec.arm is not None
            self._arm.displace(self._spec.arm.joint_names.index(fault.joint), fault.delta)
            self._clear = self._checked_pose = None  # test the knocked arm this step
            detail = f"{fault.joint} by {fault.delta} rad"
        elif isinstance(fault, ObjectMove):
            self._move_object(fault.object, fault.position)
            detail = f"{fault.object} to {fault.position}"
        else:
            assert isinstance(fault, Saturation)
            self._saturate(fault.target, fault.factor)
            detail = f"{fault.target} limits × {fault.factor}"
        self._emit(EventKind.PERTURBATION, fault.kind, detail, time=time)

    def _move_object(self, name: str, position: tuple[float, ...]) -> None:
        obj = next(o for o in self._objects if o.name == name)
        if obj.held and self._gripper is not None:
            self._gripper_events([self._gripper.release("taken away")])
        obj.position = place_object(obj.spec, position, self._spec.obstacles)
        self._resting_poses = None

    def _saturate(self, target: str, factor: float) -> None:
        if target in ("base", "all") and self._drive is not None:
            self._drive.saturate(factor)
        if target in ("arm", "all") and self._arm is not None:
            self._arm.saturate(factor)
        if target in ("gripper", "all") and self._gripper is not None:
            self._gripper.factor = factor

    # ------------------------------------------------------------------ geometry

    def _heading(self) -> float:
        return self._pose_now[2]

    def _ee_world(self) -> np.ndarray:
        assert self._arm is not None
        x, y, th = self._pose_now
        ex, ey, ez = self._arm.ee_in_base()
        c, s = math.cos(th), math.sin(th)
        return np.array([x + c * ex - s * ey, y + s * ex + c * ey, ez])

    # ------------------------------------------------------------------ state

    def _read_state(self) -> State:
        layout = self._layout
        values: list[float] = []
        rates: list[float] = []
        if layout.base is not None:
            x, y, th = self._pose_now
            values += (x, y, wrap_angle(th))
            rates += self._base_twist()
        arm = self._arm
        if arm is not None:
            values += arm.q
            rates += arm.qd
        gripper = self._gripper
        opening = holding = None
        if gripper is not None:
            opening = gripper.opening
            values.append(opening)
            rates.append(gripper.rate)
            if gripper.holding is not None:
                holding = gripper.holding.name
        q = np.array(values)
        measured = q
        if self._noise is not None:
            measured = q + self._rng.standard_normal(layout.size) * self._noise
            if layout.base is not None:
                measured[2] = wrap_angle(measured[2])
            _read_only(measured)
        return State(
            time=self._steps * self._dt,
            q=measured,
            q_true=_read_only(q),
            qd=_read_only(np.array(rates)),
            gripper_opening=opening,
            holding=holding,
            closed_on_nothing=gripper is not None and gripper.closed_on_nothing,
            base_contacts=self._base_contacts,
            arm_collisions=self._arm_collisions,
            touching=self._touching_names,
            arm_colliding=self._colliding_names,
            objects=self._object_poses(),
        )

    def _object_poses(self) -> tuple[ObjectPose, ...]:
        """Every object's pose; recomputed only when one is held or was moved since."""
        gripper = self._gripper
        resting = gripper is None or gripper.holding is None
        if resting and self._resting_poses is not None:
            return self._resting_poses
        out = []
        for o in self._objects:
            p = gripper.carried_position(o) if o.held and gripper is not None else o.position
            out.append(ObjectPose(o.name, (float(p[0]), float(p[1]), float(p[2])), o.held))
        poses = tuple(out)
        self._resting_poses = poses if resting else None
        return poses
