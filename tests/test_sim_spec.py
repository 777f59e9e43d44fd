"""The simulator spec port: bounds checked at construction, errors in our own words."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from cbdsl.errors import CbdslError
from cbdsl.sim import (
    ArmSpec,
    BaseImpulse,
    DifferentialBaseSpec,
    GripperSpec,
    JointDisplacement,
    ObjectMove,
    ObjectSpec,
    ObstacleSpec,
    PerturbationSpec,
    Saturation,
    SensorNoise,
    SimSpec,
    SimSpecError,
    make_backend,
)
from cbdsl.sim.sample import five_joint_arm, parallel_gripper, pioneer_base, sample_spec

BOX = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))


def test_sample_spec_is_the_thesis_robot() -> None:
    spec = sample_spec()
    base = spec.base
    assert isinstance(base, DifferentialBaseSpec)
    assert (base.footprint_radius, base.height, base.wheel_base) == (0.26, 0.215, 0.33)
    assert base.max_wheel_speed == 0.75 and base.mass == 9.0
    assert spec.arm.lower == (0.0,) * 5 and spec.arm.upper == (math.pi,) * 5
    assert spec.gripper.opening_range == (0.0, 0.05)
    assert [o.name for o in spec.base_obstacles] == ["crate", "table", "wall"]  # not the shelf


def test_layout_follows_the_control_coordinates() -> None:
    layout = sample_spec().layout
    assert layout.base == slice(0, 3) and layout.arm == slice(3, 8) and layout.gripper == 8
    base_only = sample_spec(arm=None, gripper=None, objects=()).layout
    assert base_only.names == ("x", "y", "theta") and base_only.arm is None
    fixed = sample_spec(base=None, gripper=None, objects=()).layout
    assert fixed.arm == slice(0, 5) and fixed.base is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"dt": 0.0}, "greater than 0"),
        ({"dt": 0.2}, "less than or equal to 0.05"),
        ({"bounds": None}, "needs bounds"),
        ({"bounds": (0.0, 0.0, -1.0, 10.0)}, "min < max"),
        ({"start_pose": (6.3, 2.3, 0.0)}, "overlaps 'crate'"),
        ({"start_pose": (0.1, 5.0, 0.0)}, "overlaps 'bounds'"),
        ({"start_arm": (0.0,) * 4}, "one angle per joint"),
        ({"start_arm": (4.0, 0.0, 0.0, 0.0, 0.0)}, "outside"),
        ({"start_gripper": 0.2}, "outside"),
        ({"arm": None}, "a gripper needs an arm"),
        ({"obstacles": (ObstacleSpec(name="bounds", polygon=BOX, z_max=1.0),)}, "not 'bounds'"),
        (
            {"objects": (ObjectSpec(name="a", size=(1, 1, 1), mass=1, position=(5, 5)),) * 2},
            "distinct",
        ),
        (
            {
                "perturbations": PerturbationSpec(
                    events=(JointDisplacement(time=1, joint="elbow", delta=0.1),)
                )
            },
            "no joint 'elbow'",
        ),
        (
            {
                "perturbations": PerturbationSpec(
                    events=(ObjectMove(time=1, object="mug", position=(1, 1)),)
                )
            },
            "no object 'mug'",
        ),
        (
            {
                "base": None,
                "perturbations": PerturbationSpec(events=(BaseImpulse(time=1, impulse=(1, 0)),)),
            },
            "needs a mobile base",
        ),
    ],
)
def test_inconsistent_specs_are_refused(change: dict, message: str) -> None:
    with pytest.raises(ValidationError, match=message):
        sample_spec(**change)


def test_checked_reports_a_cbdsl_error_not_pydantic() -> None:
    fields = sample_spec().model_dump(exclude={"base", "arm", "gripper"})
    with pytest.raises(SimSpecError) as info:
        SimSpec.checked(fields, dt=-1.0, seed="many")
    err = info.value
    assert isinstance(err, CbdslError) and not isinstance(err, ValidationError)
    messages = [d.message for d in err.diagnostics]
    assert any(m.startswith("dt: ") for m in messages)
    assert any(m.startswith("seed: ") for m in messages)
    assert SimSpec.checked(fields).dt == 0.005


@pytest.mark.parametrize(
    "change",
    [
        {"mass": 0.0},
        {"mass": math.nan},
        {"height": -0.1},
        {"wheel_base": 0.0},
        {"max_wheel_speed": math.inf},
        {"footprint_radius": None},
        {"footprint_polygon": BOX},  # and a radius: one or the other
        {"footprint_radius": None, "footprint_polygon": ((0, 0), (1, 0), (0.2, 0.2), (0, 1))},
        {"drive": "tracked"},
        {"wheels": 4},
    ],
)
def test_base_fields_are_bounded(change: dict) -> None:
    with pytest.raises(ValidationError):
        pioneer_base(**change)


def test_polygonal_footprints() -> None:
    square = ((-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2))
    base = pioneer_base(footprint_radius=None, footprint_polygon=square[::-1])
    assert base.footprint_polygon == square  # stored counter-clockwise
    assert base.bounding_radius == pytest.approx(math.sqrt(0.08))
    assert base.min_width == pytest.approx(0.4)
    assert base.moment == pytest.approx(9.0 * (0.4**2 + 0.4**2) / 12)
    backend = make_backend("pymunk", sample_spec(base=base, start_pose=(3.0, 3.0, 0.5)))
    assert backend.state().q_true[2] == 0.5


def test_obstacles_and_objects_are_checked() -> None:
    with pytest.raises(ValidationError, match="simple polygon"):
        ObstacleSpec(name="x", polygon=((0, 0), (1, 1), (1, 0), (0, 1)), z_max=1.0)
    with pytest.raises(ValidationError, match="at least 3"):
        ObstacleSpec(name="x", polygon=((0, 0), (1, 1)), z_max=1.0)
    with pytest.raises(ValidationError, match="below z_max"):
        ObstacleSpec(name="x", polygon=BOX, z_min=1.0, z_max=0.5)
    with pytest.raises(ValidationError):
        ObjectSpec(name="cup", size=(0.04, 0.0, 0.08), mass=0.1, position=(1, 1))
    with pytest.raises(ValidationError):
        ObjectSpec(name="cup", size=(0.04, 0.04, 0.08), mass=0.1, position=(1, 1, 1, 1))
    cw = ObstacleSpec(name="x", polygon=BOX[::-1], z_max=1.0)
    assert cw.polygon[0] == (0.0, 0.0) and cw.contains_xy(0.5, 0.5)  # stored counter-clockwise
    assert ObjectSpec(name="c", size=(0.1, 0.03, 0.2), mass=1, position=(0, 0)).grip_width == 0.03


def test_arm_callables_are_checked_when_built() -> None:
    arm = five_joint_arm()
    fields = arm.model_dump(exclude={"link_segments", "ee_position"})
    with pytest.raises(ValidationError, match="shape"):
        ArmSpec(
            **fields, link_segments=lambda q, p: np.zeros((2, 2, 3)), ee_position=arm.ee_position
        )
    with pytest.raises(ValidationError, match="3 finite"):
        ArmSpec(
            **fields, link_segments=arm.link_segments, ee_position=lambda q, p: np.full(3, np.nan)
        )
    with pytest.raises(ValidationError, match="one entry per joint"):
        ArmSpec(
            **{**fields, "lower": (0.0,) * 4},
            link_segments=arm.link_segments,
            ee_position=arm.ee_position,
        )
    with pytest.raises(ValidationError, match="below upper"):
        ArmSpec(
            **{**fields, "upper": (0.0,) * 5},
            link_segments=arm.link_segments,
            ee_position=arm.ee_position,
        )
    with pytest.raises(ValidationError, match="distinct"):
        ArmSpec(
            **{**fields, "joint_names": ("a",) * 5},
            link_segments=arm.link_segments,
            ee_position=arm.ee_position,
        )


def test_gripper_and_fault_fields_are_bounded() -> None:
    with pytest.raises(ValidationError, match="closed < open"):
        GripperSpec(opening_range=(0.05, 0.05), speed=0.05, reach_tolerance=0.03)
    with pytest.raises(ValidationError):
        GripperSpec(opening_range=(-0.01, 0.05), speed=0.05, reach_tolerance=0.03)
    with pytest.raises(ValidationError):
        Saturation(time=1.0, target="base", factor=1.5)
    with pytest.raises(ValidationError):
        Saturation(time=1.0, target="legs", factor=0.5)
    with pytest.raises(ValidationError):
        BaseImpulse(time=-1.0, impulse=(1.0, 0.0))
    with pytest.raises(ValidationError):
        SensorNoise(joints=-0.1)
    faults = PerturbationSpec.model_validate(
        {"events": [{"kind": "saturation", "time": 2, "target": "arm", "factor": 0.5}]}
    )
    assert isinstance(faults.events[0], Saturation)
    assert parallel_gripper().payload_on_base


def test_unknown_backend_lists_the_choices() -> None:
    with pytest.raises(SimSpecError) as info:
        make_backend("bullet", sample_spec())
    assert info.value.diagnostics[0].choices == ("kinematic", "pymunk")
