"""``cbdsl field relax``: scenarios, saved masks, exit codes, no tracebacks."""

from __future__ import annotations

import json

import numpy as np

from cbdsl.cli.app import main


def test_relax_a_scenario(capsys) -> None:
    assert main(["field", "relax", "maze"]) == 0
    out = capsys.readouterr().out
    assert "spiral maze" in out and "complete" in out and "per-cell exponents" in out


def test_relax_saved_masks_as_json(tmp_path, capsys) -> None:
    obstacles = np.zeros((20, 30), bool)
    obstacles[5:15, 10] = True
    goals = np.zeros((20, 30), bool)
    goals[10, 25] = True
    path = tmp_path / "m.npz"
    np.savez(path, obstacles=obstacles, goals=goals, lower=[0, 0], upper=[2.0, 3.0])
    assert main(["field", "relax", "--masks", str(path), "--k", "0.5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["cells"] == [20, 30] and data["completeness"]["complete"]
    assert data["relax"]["converged"]


def test_an_incomplete_field_exits_1_with_the_reason(tmp_path, capsys) -> None:
    path = tmp_path / "m.npz"
    np.savez(path, obstacles=np.zeros((10, 10), bool), goals=np.zeros((10, 10), bool))
    assert main(["field", "relax", "--masks", str(path)]) == 1
    assert "the goal set is empty" in capsys.readouterr().out


def test_input_errors_exit_1_or_2_without_traceback(tmp_path, capsys) -> None:
    assert main(["field", "relax", "--masks", str(tmp_path / "missing.npz")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    np.savez(bad, obstacles=np.zeros((10, 10), bool))
    assert main(["field", "relax", "--masks", str(bad)]) == 1
    assert "no array 'goals'" in capsys.readouterr().err
    shape = tmp_path / "shape.npz"
    np.savez(shape, obstacles=np.zeros((10, 10), bool), goals=np.zeros((10, 9), bool))
    assert main(["field", "relax", "--masks", str(shape)]) == 1
    assert "goal mask has shape (10, 9)" in capsys.readouterr().err
    assert main(["field", "relax", "base", "--omega", "2"]) == 1
    err = capsys.readouterr().err
    assert "omega" in err and "Traceback" not in err
    assert main(["field", "relax"]) == 2
    assert main(["field", "relax", "base", "--masks", str(shape)]) == 2
    degenerate = tmp_path / "deg.npz"
    np.savez(degenerate, obstacles=np.zeros((10, 1), bool), goals=np.ones((10, 1), bool))
    assert main(["field", "relax", "--masks", str(degenerate)]) == 1
    assert "at least 2 cells" in capsys.readouterr().err
