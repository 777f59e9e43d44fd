"""From the project's RobotModel and World to the simulator's narrow SimSpec port.

The simulator knows nothing of Pinocchio or world files (docs/simulator.md);
this module is the one place that translates: the base's drive and limits, the
arm's joints, limits, link capsules and end effector (Pinocchio forward
kinematics, evaluated at the identity base pose as the port requires), the
gripper's range, the world's obstacle prisms and graspable objects, and the
start state.
"""

from __future__ import annotations

import numpy as np

from cbdsl.errors import BindingError
from cbdsl.robot.model import RobotModel
from cbdsl.sim.spec import (
    ArmSpec,
    DifferentialBaseSpec,
    GripperSpec,
    HolonomicBaseSpec,
    JointDisplacement,
    ObjectSpec,
    ObstacleSpec,
    PerturbationSpec,
    SensorNoise,
    SimSpec,
)
from cbdsl.world.world import World

__all__ = ["GRASP_REACH", "arm_reach", "spec_from"]

#: How near the end effector an object's centre must be for a close to grasp it [m].
GRASP_REACH = 0.04


def _base(robot: RobotModel) -> DifferentialBaseSpec | HolonomicBaseSpec | None:
    b = robot.base
    if b is None:
        return None
    common = {
        "footprint_radius": b.footprint_radius,
        "footprint_polygon": b.footprint_polygon,
        "height": b.height,
        "mass": b.mass,
        "max_linear_acceleration": b.max_linear_acceleration,
        "max_angular_acceleration": b.max_angular_acceleration,
    }
    if b.type == "differential":
        return DifferentialBaseSpec(
            wheel_base=b.wheel_base,
            max_wheel_speed=b.max_linear_velocity,
            lookahead=b.lookahead,
            **common,
        )
    v, w = b.max_linear_velocity, b.max_angular_velocity
    return HolonomicBaseSpec(max_velocity=(v, v, w), **common)


def arm_reach(robot: RobotModel) -> float:
    """An upper bound [m] on how far from the base origin (horizontally) any link point gets.

    The arm's base frame's offset plus the length of every link plus the thickest
    radius: links are rigid, so their lengths do not depend on the joint angles.
    """
    q = robot.configuration(base=[0.0, 0.0, 0.0]) if robot.base else robot.neutral
    segments = robot.link_segments(q)
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1).sum()
    offset = float(np.hypot(*segments[0, 0, :2]))
    return offset + float(lengths) + float(robot.link_radii.max()) + 1e-6


def _arm(robot: RobotModel) -> ArmSpec:
    manip = robot.manip
    idx = np.asarray(manip.indices)
    has_base = robot.base is not None
    ee = manip.ee
    assert ee is not None  # an arm resource always names its end effector (default "ee")

    def configuration(q_arm: np.ndarray, pose: np.ndarray) -> np.ndarray:
        q = robot.neutral.copy()
        q[idx] = q_arm
        if has_base:
            q[:3] = pose
        return q

    return ArmSpec(
        joint_names=tuple(manip.coordinates),
        lower=tuple(robot.lower[idx]),
        upper=tuple(robot.upper[idx]),
        velocity_limits=tuple(robot.velocity[idx]),
        link_radii=tuple(robot.link_radii),
        reach=arm_reach(robot) if has_base else None,
        link_segments=lambda q_arm, pose: robot.link_segments(configuration(q_arm, pose)),
        ee_position=lambda q_arm, pose: robot.frame_position(configuration(q_arm, pose), ee),
    )


def _obstacles(world: World) -> tuple[ObstacleSpec, ...]:
    return tuple(
        ObstacleSpec(
            name=name,
            polygon=tuple(map(tuple, ob.footprint)),
            z_min=ob.z_min,
            z_max=ob.z_max,
        )
        for name, ob in world.obstacles.items()
    )


def _objects(world: World) -> tuple[ObjectSpec, ...]:
    out = []
    for name, ob in world.objects.items():
        size = (float(ob.size[0]), float(ob.size[1]), float(ob.size[2])) if ob.size else None
        if size is None:
            assert ob.radius is not None and ob.height is not None  # a cylinder (validated)
            size = (2 * ob.radius, 2 * ob.radius, ob.height)
        x, y, z = ob.at
        out.append(
            ObjectSpec(name=name, size=size, mass=ob.mass, position=(x, y, z + 0.5 * size[2]))
        )
    return tuple(out)


def _perturbations(
    robot: RobotModel, world: World, extra: PerturbationSpec | None
) -> PerturbationSpec:
    """The world's perturbations with ``extra``'s (a run's options) added.

    ``extra``'s sensor noise replaces the world's when it sets any; the timed
    events of both apply. A world's ``joint_displacement`` must name a joint of
    this robot's arm (the world file cannot know it): otherwise a BindingError at
    its key, with the joints there are.
    """
    own = world.perturbations
    joints = tuple(robot.manip.coordinates) if robot.find_resource("Manip") is not None else ()
    for k, event in enumerate(own.events):
        if isinstance(event, JointDisplacement) and event.joint not in joints:
            raise BindingError(
                f"perturbations.events[{k}]: joint_displacement names {event.joint!r}, "
                f"which the {robot.name} arm does not have",
                span=world.span_of("perturbations", "events", k, "joint"),
                choices=joints,
            )
    if extra is None:
        return own
    noise = extra.noise if extra.noise != SensorNoise() else own.noise
    return PerturbationSpec(noise=noise, events=(*own.events, *extra.events))


def spec_from(
    robot: RobotModel,
    world: World,
    *,
    seed: int = 0,
    dt: float = 0.005,
    perturbations: PerturbationSpec | None = None,
) -> SimSpec:
    """The simulator spec of ``robot`` in ``world``, starting from the world's start state.

    The start's arm posture applies when it has one angle per arm joint (postures
    can be keyed per robot in the world file); otherwise the arm starts neutral. A
    posture with the right count but outside the arm's limits is a
    :class:`~cbdsl.errors.BindingError`.
    """
    start = world.start
    arm = gripper = None
    start_arm = start_gripper = None
    if robot.find_resource("Manip") is not None:
        arm = _arm(robot)
        idx = np.asarray(robot.manip.indices)
        joints = start.joints
        if start.posture is not None:
            joints = world.posture(start.posture).joints(robot.name)
        start_arm = tuple(robot.neutral[idx])
        if joints is not None and len(joints) == len(idx):
            lo, hi = robot.lower[idx], robot.upper[idx]
            if np.any(np.asarray(joints) < lo - 1e-9) or np.any(np.asarray(joints) > hi + 1e-9):
                raise BindingError(
                    f"the world's start posture is outside the {robot.name} arm's joint limits",
                    span=world.span_of("start"),
                    hint=f"key the posture per robot in the world file (joints_deg.{robot.name})",
                )
            start_arm = tuple(joints)
    g = robot.gripper
    if g is not None:
        gripper = GripperSpec(
            opening_range=(float(g.lower[0]), float(g.upper[0])),
            speed=float(g.velocity[0]),
            reach_tolerance=GRASP_REACH,
        )
        start_gripper = float(np.clip(start.gripper, g.lower[0], g.upper[0]))
    b = world.bounds
    return SimSpec.checked(
        base=_base(robot),
        arm=arm,
        gripper=gripper,
        obstacles=_obstacles(world),
        objects=_objects(world),
        bounds=(b.x[0], b.y[0], b.x[1], b.y[1]),
        start_pose=tuple(float(v) for v in start.pose),
        start_arm=start_arm,
        start_gripper=start_gripper,
        perturbations=_perturbations(robot, world, perturbations),
        seed=seed,
        dt=dt,
    )
