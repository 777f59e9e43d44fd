"""The wheel carries the grammar, robots, policies and worlds, and an installed copy finds them."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (whl,) = out.glob("cbdsl-*.whl")
    return whl


def test_wheel_holds_the_data_folders(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in (
        "cbdsl/_data/grammar/cbdsl.lark",
        "cbdsl/_data/grammar/cbdsl.tables.json",
        "cbdsl/_data/robots/pioneer2_edubot.toml",
        "cbdsl/_data/robots/pioneer2_edubot.urdf",
        "cbdsl/_data/policies/experiment1.cb",
        "cbdsl/_data/policies/worlds/experiment1.toml",
        "cbdsl/_data/policies/perturb/experiment1.toml",
        "cbdsl/_data/policies/perturb/experiment2.toml",
        "cbdsl/report/glue.js",
    ):
        assert needed in names, needed


def test_installed_wheel_finds_its_data(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    probe = (
        "import cbdsl.paths as p, cbdsl.syntax as s, cbdsl.robot as r\n"
        "g = p.data_dir('grammar'); print(g)\n"
        "pol = p.data_dir('policies') / 'experiment1.cb'\n"
        "s.parse_policy(pol.read_text(encoding='utf-8'))\n"
        "import cbdsl.syntax.parser as sp\n"
        "assert sp._lark().source_path == '<deserialized>'  # the shipped tables\n"
        "print(r.robot_path('pioneer2_edubot'))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(target), "CBDSL_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    grammar, robot = out.stdout.split()
    assert grammar.startswith(str(target)) and robot.startswith(str(target))
