"""Perturbation specs: the shipped ones load, bad ones are reported at their key."""

from __future__ import annotations

from pathlib import Path

import pytest

from cbdsl.errors import DataFileError
from cbdsl.paths import data_dir
from cbdsl.sweep.spec import PerturbSpec, PerturbSpecError, load_perturb_spec

SHIPPED = sorted((data_dir("policies") / "perturb").glob("*.toml"))


def test_specs_ship_for_both_experiments() -> None:
    assert {p.stem for p in SHIPPED} >= {"experiment1", "experiment2"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_spec_loads(path: Path) -> None:
    spec = load_perturb_spec(path)
    assert spec.description
    assert spec.shove or spec.knock or spec.object_move


def test_experiment_specs_have_the_documented_faults() -> None:
    e1 = load_perturb_spec(data_dir("policies") / "perturb" / "experiment1.toml")
    assert [k.delta for k in e1.knock] == [(-0.3, 0.3)]
    assert [s.impulse for s in e1.shove] == [(0.0, 4.0)]
    e2 = load_perturb_spec(data_dir("policies") / "perturb" / "experiment2.toml")
    moves = [(m.object, m.distance, m.probability) for m in e2.object_move]
    assert moves == [("cup", (0.0, 0.05), 1.0), ("cup", (0.3, 0.4), 0.2)]
    assert len(e2.shove) == 1 and e2.success.object == "cup"


def test_a_number_is_a_fixed_range() -> None:
    spec = PerturbSpec.model_validate({"noise": {"base_xy": 0.001}})
    assert spec.noise.base_xy == (0.001, 0.001)


def _load(tmp_path: Path, text: str) -> PerturbSpec:
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return load_perturb_spec(path)


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("[[shove]]\ntime = [5.0, 1.0]\nimpulse = 1.0\n", 1, "low end"),
        ("[[shove]]\ntime = 1.0\nimpulse = [-1.0, 2.0]\n", 3, "greater than or equal"),
        ("[noise]\nbase_xyz = 0.1\n", 2, "base_xy"),
        ("[[knock]]\ntime = 1.0\n", 1, "delta"),
        ('[[saturate]]\ntarget = "legs"\ntime = 1.0\nfactor = 0.5\n', 2, "arm"),
        ('[success]\nobject = "cup"\n', 1, "both object and near"),
        ("[[shove]]\ntime = 1.0\nimpulse = 1.0\nprobability = 2\n", 4, "less than or equal"),
    ],
)
def test_bad_spec_is_reported_at_its_key(tmp_path: Path, text: str, line: int, words: str) -> None:
    with pytest.raises(PerturbSpecError) as info:
        _load(tmp_path, text)
    assert isinstance(info.value, DataFileError)
    rendered = info.value.render()
    assert f"spec.toml:{line}:" in rendered
    assert words in rendered


def test_cli_reports_a_bad_spec_with_exit_1(tmp_path: Path, capsys) -> None:
    from cbdsl.cli.app import main

    path = tmp_path / "bad.toml"
    path.write_text("[[knock]]\ntime = 1.0\ndelta = [1.0, 0.0]\n", encoding="utf-8")
    policy = data_dir("policies") / "experiment1.cb"
    code = main(
        [
            "sweep",
            str(policy),
            "--seeds",
            "1",
            "--perturb",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert code == 1
    assert "bad.toml:1:" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_dask_is_an_optional_extra_and_the_tests_install_it() -> None:
    import re
    import tomllib

    root = Path(__file__).resolve().parents[1]
    extras = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["project"][
        "optional-dependencies"
    ]

    def names(reqs: list[str]) -> set[str]:
        return {re.split(r"[<>=!~; ]", r, maxsplit=1)[0] for r in reqs}

    assert names(extras["dask"]) == {"dask[distributed]"}
    assert "dask[distributed]" in names(extras["test"])
    project = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert not any(d.startswith(("dask", "distributed")) for d in project["dependencies"])
