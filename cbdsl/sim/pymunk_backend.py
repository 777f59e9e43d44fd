"""The dynamic backend: the base is a pymunk rigid body that walls stop and impulses shove.

This plays the part of ActivMedia's Pioneer2 simulator in the thesis (section
5.1): a 2-D rigid body seen from above, with the arm, gripper and objects of
:class:`~cbdsl.sim.backend.SimBackend` riding on it.

**The drive.** The wheels are modelled as a *force-limited velocity servo*: a
kinematic control body moves with the drive's target twist and is tied to the
base by a ``PivotJoint`` (linear) and a ``GearJoint`` (angular), both with
``max_bias = 0`` so they correct velocity only, never position. Their force
and torque are capped at the wheels' traction, μ·m·g and μ·m·g·b/2. So the
base follows its commanded twist, including the differential drive's zero
sideways velocity (the tyres' grip), until something else acts on it: a wall's
contact, which is a hard constraint and wins; or a fault's impulse, after which
the servo pulls the velocity back at no more than the traction allows, and
the displacement stays.

**The world.** Obstacles that reach below the base's top become static
shapes: one ``Poly`` for a convex footprint, triangles (ear clipping) for a
non-convex one (:attr:`~cbdsl.sim.spec.SimSpec.base_walls`). The bounds are
four 1 m-thick static boxes just outside the world. Every base–obstacle
contact goes through a collision handler, which counts it per obstacle;
nothing is ignored. The collision slop is 0.2 mm
(pymunk's default of 0.1 assumes pixels).

**Determinism.** Shapes are added in spec order and stepped at a fixed dt;
Chipmunk is deterministic for the same sequence of calls, so the same seed and
commands give bit-identical trajectories. A reset builds a fresh space; the
old space's late "separate" callbacks are recognised and ignored.
"""

from __future__ import annotations

from typing import Any, ClassVar

import pymunk

from cbdsl.sim.backend import Pose, SimBackend
from cbdsl.sim.drive import Twist

__all__ = ["COLLISION_SLOP", "FAST_BODY_IO", "PymunkBackend", "SURFACE_FRICTION"]

#: Overlap pymunk tolerates between touching shapes [m].
COLLISION_SLOP = 2e-4
#: Friction coefficient of base and obstacle surfaces (Chipmunk multiplies the two).
SURFACE_FRICTION = 0.5

_BASE, _OBSTACLE = 1, 2

#: Whether the per-step body calls may bypass pymunk's property wrappers (see ``_BodyIO``).
FAST_BODY_IO = True


class PymunkBackend(SimBackend):
    """A :class:`~cbdsl.sim.protocol.Backend` with a pymunk rigid-body base."""

    name: ClassVar[str] = "pymunk"

    def _reset_base(self) -> None:
        spec = self._spec
        base = spec.base
        assert base is not None and spec.bounds is not None
        self._generation = object()
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = COLLISION_SLOP
        space.iterations = 10

        body = pymunk.Body(base.mass, base.moment)
        x, y, th = spec.start_pose
        body.position = (x, y)
        body.angle = th
        if base.footprint_radius is not None:
            shape: pymunk.Shape = pymunk.Circle(body, base.footprint_radius)
        else:
            shape = pymunk.Poly(body, list(base.footprint_polygon or ()))
        shape.friction = SURFACE_FRICTION
        shape.elasticity = 0.0
        shape.collision_type = _BASE

        servo = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        servo.position = (x, y)
        pivot = pymunk.PivotJoint(servo, body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = base.max_force
        gear = pymunk.GearJoint(servo, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = base.max_torque
        space.add(body, shape, servo, pivot, gear)

        self._shape_names: dict[pymunk.Shape, str] = {}
        for name, piece in spec.base_walls:
            self._add_static(space, piece, name)
        space.on_collision(
            _BASE, _OBSTACLE, begin=self._begin, separate=self._separate, data=self._generation
        )
        self._space, self._body, self._servo = space, body, servo
        self._io = _BodyIO(body, servo)
        self._own_mass, self._own_moment = base.mass, base.moment

    def _add_static(self, space: pymunk.Space, vertices: Any, name: str) -> None:
        shape = pymunk.Poly(space.static_body, list(vertices))
        shape.friction = SURFACE_FRICTION
        shape.elasticity = 0.0
        shape.collision_type = _OBSTACLE
        space.add(shape)
        self._shape_names[shape] = name

    def _name(self, arbiter: pymunk.Arbiter) -> str:
        a, b = arbiter.shapes
        return self._shape_names.get(b) or self._shape_names[a]

    def _begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        if data is self._generation:
            self._contact(self._name(arbiter), +1)

    def _separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        if data is self._generation:
            self._contact(self._name(arbiter), -1)

    def _step_base(self, target: Twist, dt: float) -> None:
        self._io.set_servo(target)
        self._space.step(dt)

    def _base_pose(self) -> Pose:
        return self._io.pose()

    def _base_twist(self) -> Twist:
        body = self._body
        vx, vy = body.velocity
        return (vx, vy, body.angular_velocity)

    def _push_base(self, impulse: tuple[float, float], angular: float) -> None:
        body = self._body
        body.apply_impulse_at_world_point(impulse, body.position)
        body.angular_velocity += angular / body.moment

    def _set_payload(self, mass: float) -> None:
        total = self._own_mass + mass
        self._body.mass = total
        self._body.moment = self._own_moment * total / self._own_mass


class _BodyIO:
    """The two per-step calls on the bodies: set the servo's twist, read the base's pose.

    They run every physics step, and pymunk's property wrappers (a Python
    ``__setattr__``, an assert, a ``Vec2d``) cost three times the C call under
    them. So when the bodies expose their Chipmunk pointer (pymunk 6 and 7 do)
    the setters and getters are called on it directly; otherwise, or with
    :data:`FAST_BODY_IO` off, the public properties are used. Both give
    bit-identical results (``tests/test_sim_backends.py``).
    """

    def __init__(self, body: pymunk.Body, servo: pymunk.Body) -> None:
        self._body, self._servo = body, servo
        lib: Any = getattr(getattr(pymunk, "_chipmunk", None), "lib", None)  # cffi's, untyped
        needed = ("cpBodySetVelocity", "cpBodySetAngularVelocity", "cpBodyGetPosition")
        fast = (
            FAST_BODY_IO
            and lib is not None
            and all(hasattr(lib, f) for f in (*needed, "cpBodyGetAngle"))
            and hasattr(body, "_body")
            and hasattr(servo, "_body")
        )
        if fast:
            self.set_servo = self._set_fast  # type: ignore[method-assign]
            self.pose = self._pose_fast  # type: ignore[method-assign]
            self._lib, self._cbody, self._cservo = lib, body._body, servo._body

    def set_servo(self, twist: Twist) -> None:
        self._servo.velocity = (twist[0], twist[1])
        self._servo.angular_velocity = twist[2]

    def pose(self) -> Pose:
        x, y = self._body.position
        return (x, y, self._body.angle)

    def _set_fast(self, twist: Twist) -> None:
        self._lib.cpBodySetVelocity(self._cservo, (twist[0], twist[1]))
        self._lib.cpBodySetAngularVelocity(self._cservo, twist[2])

    def _pose_fast(self) -> Pose:
        p = self._lib.cpBodyGetPosition(self._cbody)
        return (p.x, p.y, self._lib.cpBodyGetAngle(self._cbody))
