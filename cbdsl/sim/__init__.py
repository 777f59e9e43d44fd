"""Simulator backends: what the scheduler drives in place of a robot.

Two backends implement one protocol (:class:`Backend`, in :mod:`cbdsl.sim.protocol`):

* :class:`PymunkBackend`: the base is a pymunk rigid body with contacts,
  traction-limited wheels and impulses; the thesis's dynamic Pioneer2 simulator.
* :class:`KinematicBackend`: the base integrates its velocity and stops at
  walls geometrically; for fast tests and dry runs.

Both carry the same kinematic arm (capsule collisions against obstacle prisms),
gripper and objects, faults and sensor noise. They are built from a
:class:`SimSpec` (:mod:`cbdsl.sim.spec`), the narrow port that adapters from the
robot model and the world fill in. Importing this package imports pymunk and
numba; the CLI imports it lazily.
"""

from __future__ import annotations

from cbdsl.sim.backend import SimBackend
from cbdsl.sim.kinematic_backend import KinematicBackend
from cbdsl.sim.protocol import (
    Backend,
    Command,
    CommandError,
    EventKind,
    ObjectPose,
    SimEvent,
    State,
)
from cbdsl.sim.pymunk_backend import PymunkBackend
from cbdsl.sim.spec import (
    ArmSpec,
    BaseImpulse,
    BaseSpec,
    DifferentialBaseSpec,
    GripperSpec,
    HolonomicBaseSpec,
    JointDisplacement,
    ObjectMove,
    ObjectSpec,
    ObstacleSpec,
    Perturbation,
    PerturbationSpec,
    QLayout,
    Saturation,
    SensorNoise,
    SimSpec,
    SimSpecError,
)

__all__ = [
    "ArmSpec",
    "BACKENDS",
    "Backend",
    "BaseImpulse",
    "BaseSpec",
    "Command",
    "CommandError",
    "DifferentialBaseSpec",
    "EventKind",
    "GripperSpec",
    "HolonomicBaseSpec",
    "JointDisplacement",
    "KinematicBackend",
    "ObjectMove",
    "ObjectPose",
    "ObjectSpec",
    "ObstacleSpec",
    "Perturbation",
    "PerturbationSpec",
    "PymunkBackend",
    "QLayout",
    "Saturation",
    "SensorNoise",
    "SimBackend",
    "SimEvent",
    "SimSpec",
    "SimSpecError",
    "State",
    "make_backend",
]

#: The backends by name.
BACKENDS: dict[str, type[SimBackend]] = {
    KinematicBackend.name: KinematicBackend,
    PymunkBackend.name: PymunkBackend,
}


def make_backend(name: str, spec: SimSpec) -> SimBackend:
    """The backend called ``name`` (``"pymunk"`` or ``"kinematic"``) for ``spec``."""
    try:
        cls = BACKENDS[name]
    except KeyError:
        raise SimSpecError(
            f"unknown simulator backend {name!r}", choices=sorted(BACKENDS)
        ) from None
    return cls(spec)
