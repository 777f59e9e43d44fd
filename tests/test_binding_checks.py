"""Binding checks against robot and world files, with positions and choices."""

from __future__ import annotations

import glob
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cbdsl.binding.checks import check_with_binding
from cbdsl.errors import Severity
from cbdsl.syntax import parse_policy


def diags_for(main: str, *, robot: str = "pioneer2_edubot", world: str = "experiment2", extra=""):
    text = f"robot {robot}\nworld {world}\n{extra}main = {main}\n"
    return check_with_binding(parse_policy(text, file="t.cb")), text


def errors(main: str, **kw):
    ds, text = diags_for(main, **kw)
    return [d for d in ds if d.severity is Severity.ERROR], text


def only_error(main: str, **kw):
    errs, text = errors(main, **kw)
    assert len(errs) == 1, [d.message for d in errs]
    d = errs[0]
    assert d.span is not None and d.span.file == "t.cb"
    return d, text


def spanned(d, text) -> str:
    line = text.splitlines()[d.span.line - 1]
    return line[d.span.column - 1 : d.span.end_column - 1]


@pytest.mark.parametrize("path", sorted(glob.glob("policies/*.cb")))
def test_shipped_policies_bind_cleanly(path: str) -> None:
    text = Path(path).read_text(encoding="utf-8")
    errs = [
        d for d in check_with_binding(parse_policy(text, file=path)) if d.severity is Severity.ERROR
    ]
    assert errs == []


def test_unknown_resource_names_the_robots_resources() -> None:
    d, text = only_error("H^<Arm>φ(grasp)")
    assert d.message == "unknown resource 'Arm'; robot pioneer2_edubot has: Base, Manip, Gripper"
    assert d.choices == ("Base", "Manip", "Gripper") and spanned(d, text) == "Arm"


def test_aliases_bind() -> None:
    assert errors("H^<Manipulator>φ(grasp)")[0] == []


def test_gripper_has_no_grid() -> None:
    d, text = only_error("H^<Gripper>φ")
    assert "the gripper has no C-space grid" in d.message and spanned(d, text) == "Gripper"


def test_base_alone_has_no_articulated_jacobian() -> None:
    d, _ = only_error("M^<Base>φ")
    assert "the base alone has no articulated Jacobian" in d.message


def test_unknown_target_lists_the_world_names() -> None:
    d, text = only_error("H^<Base>φ(kitchen)")
    assert "kitchen" in d.message and "pickup" in d.choices and spanned(d, text) == "kitchen"


@pytest.mark.parametrize(
    ("main", "needle", "choice"),
    [
        ("H^<Base>φ(grasp)", "is not a base position", "pickup"),
        ("H^<Manip>φ(pickup)", "is a base position", "grasp"),
    ],
)
def test_goal_kind_must_suit_the_resource(main, needle, choice) -> None:
    d, _ = only_error(main)
    assert needle in d.message and choice in d.choices


@pytest.mark.parametrize(
    ("main", "needle"),
    [
        ("G^<Gripper>φ(squeeze)", "G takes one action, open or close"),
        ("G^<Gripper>φ(close, width=0.5)", "width= takes an opening within"),
        ("G^<Manip>φ(close)", "a gripper controller binds the gripper"),
        ("H^<Manip>φ(grasp, hold=ee)", "applies to H^<Base>"),
        ("H^<Base>φ(pickup, speed=2)", "unknown keyword 'speed'"),
        ("H^<Base>φ[θ/X](pickup)", "σ symbol 'θ' belongs to no resource"),
        ("M^<Manip>φ(grasp)", "M takes no goal"),
    ],
)
def test_atom_errors(main: str, needle: str) -> None:
    d, _ = only_error(main)
    assert needle in d.message


@pytest.mark.parametrize(
    ("main", "spanned_text", "message", "choices"),
    [
        ("M^<Manip>φ(frame=3)", "3", "frame= takes a frame name, e.g. frame=ee", ()),
        ("M^<Manip>φ(gain=3)", "gain", "M^<Manip>: unknown keyword 'gain'", ("frame",)),
        ("H^<Base>φ(pickup, tolerance=0)", "0", "tolerance= takes a positive distance [m]", ()),
        (
            "G^<Gripper>φ(close, expect=maybe)",
            "maybe",
            "expect= takes object or none",
            ("object", "none"),
        ),
        (
            "G^<Gripper>φ(close, widht=0.01)",
            "widht",
            "G^<Gripper>: unknown keyword 'widht'",
            ("width", "expect"),
        ),
    ],
)
def test_each_type_checks_its_own_keywords(main, spanned_text, message, choices) -> None:
    """A type's keywords are its own: an unknown one lists them, a bad value is at the value."""
    d, text = only_error(main)
    assert (d.message, spanned(d, text), d.choices) == (message, spanned_text, choices)


def test_options_are_validated() -> None:
    d, text = only_error("H^<Base>φ(pickup)", extra="option subject_to = magic\n")
    assert d.choices == ("projection", "search", "nullspace") and spanned(d, text) == "magic"
    d, _ = only_error("H^<Base>φ(pickup)", extra="option retries = -1\n")
    assert "retries" in d.message
    d, _ = only_error("H^<Base>φ(pickup)", extra="option colour = 3\n")
    assert d.choices == ("subject_to", "timeout", "retries")


def test_a_sequence_inside_subject_to_is_rejected() -> None:
    d, text = only_error("H^<Base>φ(pickup) ◁ (H^<Manip>φ(stow) → H^<Manip>φ(carry))")
    assert "cannot stand inside ◁ or ;" in d.message
    assert spanned(d, text).lstrip("(").startswith("H^<Manip>φ(stow) →")


def test_unknown_robot_and_world_in_the_header() -> None:
    errs, _ = errors("H^<Base>φ(pickup)", robot="r2d2", world="mars")
    msgs = " | ".join(d.message for d in errs)
    assert "unknown robot 'r2d2'" in msgs and "no world named 'mars'" in msgs
    assert all(d.span is not None and d.span.line in (1, 2) for d in errs)


def test_warnings_for_shared_actuators_and_no_free_dimensions() -> None:
    ds, _ = diags_for("H^<Base>φ(pickup) ◁ (H^<Manip>φ(stow) ; M^<Manip>φ)")
    warns = [d.message for d in ds if d.severity is Severity.WARNING]
    assert any("write the same actuators" in m for m in warns)
    ds, _ = diags_for("H^<Manip>φ(grasp) ◁ H^<Manip>φ(stow)")
    warns = [d.message for d in ds if d.severity is Severity.WARNING]
    assert any("no actuator dimensions left" in m for m in warns)
    assert [d for d in ds if d.severity is Severity.ERROR] == []


def test_check_cli_reports_binding_errors(tmp_path) -> None:
    p = tmp_path / "bad.cb"
    p.write_text("robot pioneer2_edubot\nworld experiment1\nmain = H^<Arm>φ(B)\n", encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "cbdsl", "check", str(p)], capture_output=True, text=True
    )
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert f"{p}:3:11: error: unknown resource 'Arm'" in out.stderr


def test_a_definition_main_does_not_use_is_bound_too(tmp_path) -> None:
    from cbdsl.binding.checks import check_with_binding
    from cbdsl.syntax import parse_policy

    text = (
        "robot pioneer2_edubot\nworld experiment1\n"
        "unused(x) = H^<Arm>φ(x) ◁ H^<Base>φ(Q)\nmain = H^<Base>φ(B)\n"
    )
    errors = [
        d for d in check_with_binding(parse_policy(text, file="u.cb")) if d.severity == "error"
    ]
    assert [(d.span.line, d.span.column) for d in errors] == [(3, 16), (3, 37)]
    assert "unknown resource 'Arm'" in errors[0].message
    assert "no target 'Q'" in errors[1].message  # the parameter x is left to the call


def test_a_base_carrying_a_posture_avoids_what_the_arm_would_hit() -> None:
    """move(dropoff, carry): the base's map holds the shelf the carried arm cannot pass."""
    import numpy as np

    from cbdsl.binding.binder import bind
    from cbdsl.syntax import parse_policy

    def base_obstacles(posture: str):
        main = f"H^<Base>φ(dropoff) ◁ H^<Manip>φ({posture})"
        bound = bind(parse_policy(f"robot pioneer2_edubot\nworld experiment2\nmain = {main}\n"))
        base = next(c for c in bound.steps[0].controllers if c.label.startswith("H^<Base>"))
        return base.cspace.grid, np.asarray(base.cspace.masks(bound.robot_model.neutral)[0])

    grid, carry = base_obstacles("carry")  # the hand at 0.41 m: the shelf's height
    _, stow = base_obstacles("stow")  # folded below 0.34 m: passes under it
    shelf = grid.cell_of(np.array([6.5, 6.0]))
    assert carry[shelf] and not stow[shelf]
    assert carry.sum() > stow.sum()


def test_a_definition_used_twice_reports_its_warning_once() -> None:
    extra = "m(p) = H^<Manip>φ(grasp) ◁ H^<Manip>φ(p)\n"
    ds, _ = diags_for("m(stow) → m(carry)", extra=extra)
    warns = [d for d in ds if d.severity is Severity.WARNING]
    assert len(warns) == 1 and "no actuator dimensions left" in warns[0].message
    assert (warns[0].span.line, warns[0].span.column) == (3, 8)
    ds, _ = diags_for("H^<Manip>φ(grasp) ◁ H^<Manip>φ(stow) → H^<Manip>φ(grasp) ◁ H^<Manip>φ(stow)")
    warns = [d for d in ds if d.severity is Severity.WARNING]
    assert [d.span.column for d in warns] == [8, 47]  # two places: two warnings


def test_search_mode_warns_where_a_base_without_hold_cannot_move_the_held_hand() -> None:
    from cbdsl.binding.binder import bind
    from cbdsl.composition.tree import Mode
    from cbdsl.errors import Severity
    from cbdsl.syntax import parse_policy

    text = "robot pioneer2_edubot\nworld experiment1\nmain = H^<Base>φ(B) ◁ H^<Manip>φ(line)\n"
    policy = parse_policy(text, file="w.cb")
    warned = [d for d in bind(policy, mode=Mode.SEARCH).notes if d.severity is Severity.WARNING]
    assert len(warned) == 1 and "search mode" in warned[0].message
    assert (warned[0].span.line, warned[0].span.column) == (3, 8) and "'line'" in warned[0].message
    assert "hold=ee" in warned[0].hint
    # projection, or the same base carrying the hand with hold=ee: nothing to warn of
    assert not [d for d in bind(policy).notes if d.severity is Severity.WARNING]
    held = parse_policy(text.replace("φ(B)", "φ(B, hold=ee)"), file="w.cb")
    assert not [d for d in bind(held, mode=Mode.SEARCH).notes if d.severity is Severity.WARNING]


def test_a_base_goal_no_holding_place_reaches_heads_for_the_nearest_that_do() -> None:
    """Figure 5.5's world: B is 0.78 m beyond any place from which the hand holds the line.
    The base's map is the composed one (the cells that cannot hold are obstacles, so the
    block is passed on the line's side), its goal the holding cells nearest B, and a note
    at B's argument says so."""
    from cbdsl.binding.binder import bind
    from cbdsl.controllers.constrained import HoldFrame

    text = (
        "robot pioneer2_edubot\nworld experiment1_obstacle\n"
        "main = H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)\n"
    )
    bound = bind(parse_policy(text, file="o.cb"))
    notes = [d for d in bound.notes if "'B' lies where the hand cannot hold 'line'" in d.message]
    assert len(notes) == 1 and notes[0].severity is Severity.NOTE
    assert (notes[0].span.line, notes[0].span.column) == (3, 18)
    assert "0.78 m from 'B'" in notes[0].message
    (base,) = [c for c in bound.steps[0].controllers if isinstance(c, HoldFrame)]
    obstacles, goals = base.inner.cspace.masks(bound.robot_model.neutral)
    grid = base.inner.cspace.grid
    cells = np.argwhere(goals)
    centres = grid.centre(cells)
    assert len(cells) and not obstacles[goals].any()
    assert np.all(np.linalg.norm(centres - (8.0, 3.0), axis=1) < 0.78 + 0.25)
    # the cells the block leaves on its south side cannot hold the line: obstacles here
    assert obstacles[grid.cell_of(np.array([5.0, 2.2]))]
    assert not obstacles[grid.cell_of(np.array([5.0, 3.8]))]  # and between block and line
