"""Drawing a run's faults: a pure function of the spec, the seed and the run's robot and world."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.errors import UsageError
from cbdsl.paths import data_dir
from cbdsl.sweep.draw import DrawContext, draw_faults, fault_columns, size_columns
from cbdsl.sweep.spec import PerturbSpec, load_perturb_spec
from cbdsl.world.perturbations import BaseImpulse, JointDisplacement, ObjectMove, Saturation

CONTEXT = DrawContext(
    joints=("theta1", "theta2", "theta3", "theta4", "theta5"), objects={"cup": (1.0, 2.0)}
)
KEY = ("pioneer2_edubot", "experiment2")

SPEC = PerturbSpec.model_validate(
    {
        "noise": {"base_xy": [0.0, 0.002], "joints": [0.0, 0.001]},
        "start": {"x": [-0.02, 0.02], "y": [-0.02, 0.02], "theta_deg": [-2.0, 2.0]},
        "shove": [{"time": [5.0, 20.0], "impulse": [0.0, 4.0], "direction_deg": [0.0, 360.0]}],
        "knock": [{"time": [6.0, 18.0], "joints": ["theta2", "theta3"], "delta": [-0.3, 0.3]}],
        "object_move": [
            {"object": "cup", "time": [34.5, 36.5], "distance": [0.0, 0.05]},
        ],
        "saturate": [{"target": "arm", "time": [10.0, 30.0], "factor": [0.5, 1.0]}],
    }
)

seeds = st.integers(min_value=0, max_value=2**32 - 1)


@given(seeds)
def test_the_same_seed_draws_the_same_faults(seed: int) -> None:
    assert draw_faults(SPEC, seed, KEY, CONTEXT) == draw_faults(SPEC, seed, KEY, CONTEXT)


def test_different_seeds_draw_different_faults() -> None:
    drawn = [draw_faults(SPEC, seed, KEY, CONTEXT).values for seed in range(20)]
    for column in ("shove1_time_s", "knock1_delta_rad", "move1_distance_m", "start_dx_m"):
        assert len({v[column] for v in drawn}) == 20, column


def test_the_draws_are_pinned_across_machines() -> None:
    """SeedSequence and PCG64 are stable across NumPy versions and platforms: so are the draws."""
    v = draw_faults(SPEC, 0, KEY, CONTEXT).values
    assert (v["shove1_time_s"], v["knock1_joint"], v["knock1_delta_rad"]) == (
        11.580639,
        "theta3",
        0.290452476,
    )
    assert v["move1_distance_m"] == 0.009077751
    other_world = draw_faults(SPEC, 0, ("pioneer2_edubot", "experiment1"), CONTEXT).values
    assert other_world["shove1_time_s"] != v["shove1_time_s"]


@given(seeds)
def test_every_draw_lies_in_its_range(seed: int) -> None:
    faults = draw_faults(SPEC, seed, KEY, CONTEXT)
    v = faults.values
    assert 0.0 <= v["noise_base_xy_m"] <= 0.002
    assert v["noise_base_theta_rad"] == 0.0
    assert all(-0.02 <= v[c] <= 0.02 for c in ("start_dx_m", "start_dy_m"))
    assert abs(v["start_dtheta_rad"]) <= math.radians(2.0) + 1e-9
    assert 5.0 <= v["shove1_time_s"] <= 20.0 and 0.0 <= v["shove1_impulse_ns"] <= 4.0
    assert v["knock1_joint"] in ("theta2", "theta3") and abs(v["knock1_delta_rad"]) <= 0.3
    assert 34.5 <= v["move1_time_s"] <= 36.5 and 0.0 <= v["move1_distance_m"] <= 0.05
    assert 0.5 <= v["saturate1_factor"] <= 1.0
    assert faults.start_offset == (v["start_dx_m"], v["start_dy_m"], v["start_dtheta_rad"])


@given(seeds)
def test_the_simulator_gets_what_the_row_records(seed: int) -> None:
    faults = draw_faults(SPEC, seed, KEY, CONTEXT)
    v, events = faults.values, faults.perturbations.events
    assert [e.time for e in events] == sorted(e.time for e in events)
    (shove,) = [e for e in events if isinstance(e, BaseImpulse)]
    assert math.hypot(*shove.impulse) == pytest.approx(v["shove1_impulse_ns"], abs=1e-8)
    (knock,) = [e for e in events if isinstance(e, JointDisplacement)]
    assert (knock.joint, knock.delta, knock.time) == (
        v["knock1_joint"],
        v["knock1_delta_rad"],
        v["knock1_time_s"],
    )
    (move,) = [e for e in events if isinstance(e, ObjectMove)]
    moved = math.hypot(move.position[0] - 1.0, move.position[1] - 2.0)
    assert moved == pytest.approx(v["move1_distance_m"], abs=1e-8)
    (sat,) = [e for e in events if isinstance(e, Saturation)]
    assert (sat.target, sat.factor) == ("arm", v["saturate1_factor"])
    assert faults.perturbations.noise.base_xy == v["noise_base_xy_m"]


def test_adding_a_fault_leaves_the_other_draws_as_they_were() -> None:
    more = SPEC.model_copy(
        update={"shove": (*SPEC.shove, SPEC.shove[0]), "knock": (*SPEC.knock, SPEC.knock[0])}
    )
    for seed in range(5):
        a = draw_faults(SPEC, seed, KEY, CONTEXT).values
        b = draw_faults(more, seed, KEY, CONTEXT).values
        assert {k: b[k] for k in a} == a
        assert b["shove2_time_s"] != b["shove1_time_s"]


def test_a_fault_that_does_not_happen_leaves_its_cells_empty() -> None:
    never = PerturbSpec.model_validate(
        {"shove": [{"time": 1.0, "impulse": 1.0, "probability": 0.0}]}
    )
    faults = draw_faults(never, 3, KEY, CONTEXT)
    assert faults.perturbations.events == ()
    assert faults.values["shove1_time_s"] is None and faults.values["shove1_impulse_ns"] is None


def test_a_probability_draws_the_fault_in_about_that_share_of_runs() -> None:
    half = PerturbSpec.model_validate(
        {"shove": [{"time": 1.0, "impulse": 1.0, "probability": 0.5}]}
    )
    n = sum(bool(draw_faults(half, s, KEY, CONTEXT).perturbations.events) for s in range(400))
    assert 160 < n < 240


def test_fixed_values_are_drawn_as_given() -> None:
    fixed = PerturbSpec.model_validate(
        {"knock": [{"time": 7.0, "joints": ["theta3"], "delta": 0.25}]}
    )
    v = draw_faults(fixed, 11, KEY, CONTEXT).values
    assert (v["knock1_time_s"], v["knock1_joint"], v["knock1_delta_rad"]) == (7.0, "theta3", 0.25)


def test_an_empty_joint_list_knocks_any_joint_of_the_arm() -> None:
    spec = PerturbSpec.model_validate({"knock": [{"time": 1.0, "delta": 0.1}]})
    joints = {draw_faults(spec, s, KEY, CONTEXT).values["knock1_joint"] for s in range(60)}
    assert joints == set(CONTEXT.joints)


def test_a_knock_of_a_joint_the_arm_lacks_lists_the_joints() -> None:
    spec = PerturbSpec.model_validate({"knock": [{"time": 1.0, "joints": ["elbow"], "delta": 0.1}]})
    with pytest.raises(UsageError) as info:
        draw_faults(spec, 0, KEY, CONTEXT)
    text = info.value.render()
    assert "elbow" in text and "theta2" in text


def test_a_knock_on_a_robot_without_an_arm_is_refused() -> None:
    spec = PerturbSpec.model_validate({"knock": [{"time": 1.0, "delta": 0.1}]})
    with pytest.raises(UsageError, match="arm"):
        draw_faults(spec, 0, KEY, DrawContext())


def test_moving_an_object_the_world_lacks_lists_the_objects() -> None:
    spec = PerturbSpec.model_validate(
        {"object_move": [{"object": "mug", "time": 1.0, "distance": 0.01}]}
    )
    with pytest.raises(UsageError) as info:
        draw_faults(spec, 0, KEY, CONTEXT)
    assert "cup" in info.value.render()


def test_columns_are_a_function_of_the_spec() -> None:
    cols = fault_columns(SPEC)
    assert list(draw_faults(SPEC, 0, KEY, CONTEXT).values) == cols
    assert len(cols) == len(set(cols))
    sizes = [c for c, _ in size_columns(SPEC)]
    assert set(sizes) <= set(cols)
    assert "noise_joints_rad" in sizes and "noise_base_xy_m" in sizes


@pytest.mark.parametrize("name", ["experiment1", "experiment2"])
def test_shipped_specs_draw_the_faults_the_issue_asks_for(name: str) -> None:
    spec = load_perturb_spec(data_dir("policies") / "perturb" / f"{name}.toml")
    carried_off = 0
    for seed in range(50):
        events = draw_faults(spec, seed, ("pioneer2_edubot", name), CONTEXT).perturbations.events
        shoves = [e for e in events if isinstance(e, BaseImpulse)]
        assert len(shoves) == 1 and math.hypot(*shoves[0].impulse) <= 4.0 + 1e-9
        knocks = [e for e in events if isinstance(e, JointDisplacement)]
        moves = [e for e in events if isinstance(e, ObjectMove)]
        if name == "experiment1":
            assert len(knocks) == 1 and abs(knocks[0].delta) <= 0.3 and not moves
        else:  # a move of up to 5 cm, then now and then a carry-off out of the arm's reach
            assert len(moves) in (1, 2) and not knocks
            assert math.hypot(moves[0].position[0] - 1.0, moves[0].position[1] - 2.0) <= 0.05
            if len(moves) == 2:
                carried_off += 1
                dx, dy = moves[1].position[0] - 1.0, moves[1].position[1] - 2.0
                assert 0.3 <= math.hypot(dx, dy) <= 0.4 and dx >= 0.5 * math.hypot(dx, dy)
                assert moves[1].time > moves[0].time
    if name == "experiment2":  # in one run in five (probability 0.2): some seeds of 50 retry
        assert 4 <= carried_off <= 18
