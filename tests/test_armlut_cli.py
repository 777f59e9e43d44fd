"""``cbdsl armlut``: the tables' summary, a world mapped at a base pose, errors and exit codes."""

from __future__ import annotations

import json

import pytest

from cbdsl.cli.app import main

COARSE = ["--cells", "8", "4", "4", "4", "2"]


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CBDSL_CACHE_DIR", str(tmp_path / "cache"))


def test_the_summary_reports_the_tables(capsys) -> None:
    assert main(["armlut", "pioneer2_edubot", *COARSE]) == 0
    out = capsys.readouterr().out
    assert "8 × 4 × 4 × 4 × 2 = 1,024 cells" in out and "built in" in out
    assert main(["armlut", "pioneer2_edubot", *COARSE]) == 0
    assert "loaded from the cache" in capsys.readouterr().out


def test_a_world_at_a_base_pose_as_json(capsys) -> None:
    argv = ["armlut", "pioneer2_edubot", *COARSE, "--world", "experiment2"]
    argv += ["--base", "8", "7.5", "0", "--target", "release", "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["size"] == 1024 and report["world"] == "experiment2"
    assert 0.0 < report["obstacle_share"] < 1.0 and report["goal_cells"] > 0
    assert report["points"][-1] == "ee" and len(report["r_cell"]) == 3


def test_degrees_turn_the_base(capsys) -> None:
    argv = ["armlut", "pioneer2_edubot", *COARSE, "--world", "open", "--json"]
    assert main([*argv, "--base", "5", "5", "90", "--degrees"]) == 0
    assert json.loads(capsys.readouterr().out)["base"][2] == pytest.approx(1.5707963, abs=1e-6)


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["nobot"], 2, "unknown robot 'nobot'"),
        (["pioneer2_edubot", "--cells", "3", "3"], 2, "--cells takes 5 counts"),
        (["pioneer2_edubot", "--target", "release"], 2, "need --world"),
        (["pioneer2_edubot", "--world", "experiment2"], 2, "--world needs --base"),
        (
            [
                "pioneer2_edubot",
                *COARSE,
                "--world",
                "experiment2",
                "--base",
                "8",
                "7.5",
                "0",
                "--target",
                "nope",
            ],
            1,
            "has no target 'nope'",
        ),
        (
            [
                "pioneer2_edubot",
                *COARSE,
                "--world",
                "experiment2",
                "--base",
                "8",
                "7.5",
                "0",
                "--target",
                "pickup",
            ],
            1,
            "not a base target",
        ),
        (["pioneer2_edubot", *COARSE, "--world", "nowhere", "--base", "1", "1", "0"], 1, "nowhere"),
    ],
)
def test_errors_have_exit_codes_and_no_traceback(capsys, argv, code, message) -> None:
    assert main(["armlut", *argv]) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
