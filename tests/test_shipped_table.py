"""``python3 tasks.py experiments``: the table of every shipped policy in every mode."""

from __future__ import annotations

from cbdsl.paths import data_dir
from cbdsl.scenarios.shipped import MODES, OTHER_ROBOTS, cases, run_case


def test_every_shipped_policy_runs_in_every_mode_and_experiment1_on_every_robot() -> None:
    policies = sorted(p.stem for p in data_dir("policies").glob("*.cb"))
    got = cases()
    assert {(p, m) for p, r, m in got if r is None} == {(p, m) for p in policies for m in MODES}
    assert [(p, r) for p, r, m in got if r is not None] == [
        ("experiment1", r) for r in OTHER_ROBOTS
    ]


def test_a_row_reports_the_runs_outcome_contacts_and_objects() -> None:
    row = run_case("fetch", None, "projection")
    assert row.outcome == "converged" and row.robot == "pioneer2_edubot"
    assert row.contacts == 0 and row.violations == 0 and row.hand_share == 1.0
    assert row.objects.startswith("cup held")
    cells = row.markdown().strip("|").split("|")
    assert len(cells) == 9 and cells[2].strip() == "projection"
