"""The fourth shipped robot: the Panda on its rover picks a mug up in the kitchen.

``policies/kitchen.cb`` drives to the counter, reaches for the mug under the wall
shelf with the arm's manipulability subordinate to the reach, grasps it, carries it
in the SRDF's ``default`` posture, puts it on the table and lets go: in the default
subject-to mode, on the pymunk backend, with no contact at all.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbdsl.paths import data_dir

POLICY = data_dir("policies") / "kitchen.cb"


@pytest.fixture(scope="module")
def kitchen():
    from cbdsl import run

    return run(str(POLICY), max_time=120.0)


def test_the_kitchen_policy_converges_with_every_step(kitchen) -> None:
    s = kitchen.summary
    assert s.outcome == "converged"
    assert [step.outcome for step in s.steps] == ["converged"] * 8
    assert not any(step.retry for step in s.steps)
    assert s.sim_time_s < 120.0


def test_nothing_touches_anything(kitchen) -> None:
    s = kitchen.summary
    assert s.contacts.arm.count == 0 and s.contacts.base.count == 0
    assert s.subject_to.violations == 0


def test_the_mug_ends_on_the_table_within_3_cm_of_its_place(kitchen) -> None:
    from cbdsl.world.load import load_world

    mug = kitchen.summary.objects["mug"]
    assert mug.grasps == 1 and not mug.held
    assert mug.nearest_target == "place"
    assert mug.from_nearest_target_m is not None and mug.from_nearest_target_m < 0.03
    world = load_world("kitchen")
    table = world.obstacles["table"]
    assert mug.position[2] == pytest.approx(table.z_max + 0.08, abs=1e-6)  # resting on it
    place = np.asarray(world.target("place").bounds[0])
    assert np.linalg.norm(np.asarray(mug.position) - place) == pytest.approx(
        mug.from_nearest_target_m
    )


def test_the_base_stopped_in_front_of_the_table(kitchen) -> None:
    base = kitchen.summary.base
    assert base is not None
    assert np.hypot(base.final[0] - 4.6, base.final[1] - 1.5) < 0.25


def test_the_shelf_is_in_the_arms_map_at_the_counter() -> None:
    """At the counter the shelf (0.5 m above the arm's base) blocks arm cells."""
    from cbdsl.cspace.arm import ArmLookup
    from cbdsl.robot import load_robot
    from cbdsl.world.load import load_world

    world = load_world("kitchen")
    lookup = ArmLookup.build(load_robot("panda_rover"))
    pose = (*world.target("counter_front").position, math.pi / 2)
    empty = world.model_copy(update={"obstacles": {"counter": world.obstacles["counter"]}})
    shelf = lookup.world_obstacle_cells(world, pose) & ~lookup.world_obstacle_cells(empty, pose)
    assert np.count_nonzero(shelf) > 0.01 * lookup.size


def test_a_reach_on_the_coarse_7_joint_grid_is_warned_of_at_its_target() -> None:
    """Within tolerance + r_cell H goes straight at the target: binding says so, located."""
    from cbdsl.errors import Severity
    from cbdsl.running import load_policy

    notes = [n for n in load_policy(str(POLICY)).bound.notes if n.severity is Severity.WARNING]
    assert [(n.span.line, n.span.column) for n in notes] == [(17, 13), (21, 13)]
    assert "'grasp' H moves the hand straight at it" in notes[0].message
    assert "median r_cell" in notes[0].message and "more cells per joint" in notes[0].hint


def test_the_thesis_arm_is_not_coarse() -> None:
    from cbdsl.binding.binder import COARSE_ARM
    from cbdsl.cspace.arm import ArmLookup
    from cbdsl.robot import load_robot

    r_cell, reach = ArmLookup.build(load_robot("pioneer2_edubot")).reach_figures()
    assert r_cell < COARSE_ARM * reach
    r_cell, reach = ArmLookup.build(load_robot("panda_rover")).reach_figures()
    assert r_cell > COARSE_ARM * reach
