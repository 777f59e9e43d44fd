"""A controller type from an installed package: the keep-distance example of docs/controllers.md.

``tests/plugin_keepdistance`` is a package that declares the type ``K`` as an
entry point of the group ``cbdsl.controllers``. It is built and installed (by
pip, offline, with the hatchling beside these tests) into a temporary folder,
and fresh interpreters with that folder on their path check and run policies
that compose K with H: static checks included (a bad keyword of K is a located
error listing its valid keywords), then a run in which K, dominant, keeps the
base away from a point H alone drives past.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "tests" / "plugin_keepdistance"
WORLD = PLUGIN / "keepout.toml"
#: the post K keeps away from (targets.post in keepout.toml) [m]
POST = (5.0, 3.1)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The plug-in installed into a folder of its own (no network, no index)."""
    target = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("build")
    env = {**os.environ, "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-build-isolation",
         "--no-deps", "--target", str(target), str(PLUGIN)],
        check=True, capture_output=True, text=True, env={**env, "TMPDIR": str(build)},
    )  # fmt: skip
    return target


def _python(site: Path, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, env=env, cwd=cwd or ROOT
    )


def _policy(tmp_path: Path, main: str, name: str = "p.cb") -> Path:
    path = tmp_path / name
    path.write_text(f'robot pioneer2_edubot\nworld "{WORLD}"\n\nmain = {main}\n', encoding="utf-8")
    return path


def test_the_entry_point_makes_k_a_type_the_checker_knows(site: Path, tmp_path: Path) -> None:
    good = _policy(tmp_path, "H^<Base>φ(B) ◁ K^<Base>φ(post, distance=1.0)")
    out = _python(site, "-m", "cbdsl", "check", str(good))
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""  # a clean check says nothing
    unknown = _python(site, "-m", "cbdsl", "check", "--expr", "Q^<Base>φ")
    assert unknown.returncode == 1
    assert "<expr>:1:1: error: unknown controller type 'Q'" in unknown.stderr
    assert "valid choices: G, H, K, M" in unknown.stderr


def test_a_bad_keyword_of_k_is_located_with_its_choices(site: Path, tmp_path: Path) -> None:
    bad = _policy(tmp_path, "H^<Base>φ(B) ◁ K^<Base>φ(post, radius=1.0)")
    out = _python(site, "-m", "cbdsl", "check", str(bad))
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert f"{bad}:4:39: error: K^<Base>: unknown keyword 'radius'" in out.stderr
    assert "valid choices: distance" in out.stderr


def test_k_checks_its_resources_arguments_and_values(site: Path, tmp_path: Path) -> None:
    cases = {
        "K^<Manip>φ(post)": ("4:11", "K^<Manip>: K keeps the base away from a point"),
        "K^<Base>φ(line)": ("4:18", "K^<Base>: K takes one base target to keep away from"),
        "K^<Base>φ(post, distance=-1)": ("4:33", "distance= takes a positive distance [m]"),
        "K^<Base,Manip>φ(post)": ("4:11", "K binds exactly one resource, not 2"),
    }
    for i, (main, (where, message)) in enumerate(cases.items()):
        path = _policy(tmp_path, main, f"case{i}.cb")
        out = _python(site, "-m", "cbdsl", "check", str(path))
        assert out.returncode == 1, main
        assert f"{path}:{where}: error: {message}" in out.stderr, (main, out.stderr)
    choices = _python(site, "-m", "cbdsl", "check", str(tmp_path / "case1.cb"))
    assert "valid choices: A, B, post" in choices.stderr


_RUN = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    import cbdsl

    results = {}
    for label, main in (("composite", sys.argv[2]), ("alone", sys.argv[3])):
        text = f'robot pioneer2_edubot\\nworld "{sys.argv[1]}"\\nmain = {main}\\n'
        run = cbdsl.run(cbdsl.load_policy(text), backend="kinematic", max_time=60.0, seed=1)
        t = run.trajectory
        k = [v for name, v in t.items() if name.startswith("potential[K")]
        results[label] = {
            "outcome": run.outcome,
            "min_distance": float(np.hypot(t["x"] - 5.0, t["y"] - 3.1).min()),
            "end_x": float(t["x"][-1]),
            "k_active": bool(k and np.nanmax(k[0]) > 0),
        }
    print(json.dumps(results))
    """
)


def test_k_dominant_keeps_h_away_from_the_post(site: Path) -> None:
    out = _python(
        site,
        "-c",
        _RUN,
        str(WORLD),
        "H^<Base>φ(B) ◁ K^<Base>φ(post, distance=1.0)",
        "H^<Base>φ(B)",
    )
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    alone, composite = res["alone"], res["composite"]
    # H alone drives to B, straight past the post
    assert alone["outcome"] == "converged" and alone["end_x"] > 7.9
    assert alone["min_distance"] < 0.5
    # K, dominant, acted (its potential rose) and H stayed outside most of the 1 m circle:
    # H converges where its descent points into the circle, short of the post
    assert composite["outcome"] == "converged" and composite["k_active"]
    assert composite["min_distance"] > 0.8
    assert composite["end_x"] < POST[0]


_REGISTER = textwrap.dedent(
    """
    import dataclasses
    import cbdsl
    from cbdsl.binding.checks import check_with_binding
    from cbdsl.syntax import parse_policy
    from cbdsl_keepdistance import KEEP_DISTANCE

    assert isinstance(KEEP_DISTANCE, cbdsl.ControllerType)
    cbdsl.register_controller(dataclasses.replace(KEEP_DISTANCE, name="D"))
    text = open(__import__("sys").argv[1], encoding="utf-8").read()
    print([d.message for d in check_with_binding(parse_policy(text))])
    """
)


def test_register_controller_adds_a_type_in_process(site: Path, tmp_path: Path) -> None:
    path = _policy(tmp_path, "H^<Base>φ(B) ◁ D^<Base>φ(post, far=2)")
    out = _python(site, "-c", _REGISTER, str(path))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[\"D^<Base>: unknown keyword 'far'\"]"


def test_an_entry_point_that_cannot_load_is_a_located_error(site: Path, tmp_path: Path) -> None:
    broken = tmp_path / "broken"
    info = broken / "cbdsl_broken-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: cbdsl-broken\nVersion: 0.1\n", encoding="utf-8"
    )
    (info / "entry_points.txt").write_text(
        "[cbdsl.controllers]\nX = cbdsl_no_such_module:TYPE\n", encoding="utf-8"
    )
    env_site = Path(f"{broken}{os.pathsep}{site}")
    out = _python(env_site, "-m", "cbdsl", "check", "--expr", "X^<Base>φ ◁ H^<Base>φ")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert "internal error" not in out.stderr
    assert "<expr>:1:1: error: controller type 'X' could not be loaded: ModuleNotFoundError" in (
        out.stderr
    )
    assert "cbdsl_no_such_module:TYPE" in out.stderr
    listed = _python(env_site, "-c", _LIST)
    assert listed.returncode == 0, listed.stderr
    assert "  X  (controller type 'X' could not be loaded: ModuleNotFoundError" in listed.stdout
    assert "  K  keep the base at least a distance [m]" in listed.stdout


_LIST = textwrap.dedent(
    """
    from cbdsl.repl.session import ReplSession

    print(ReplSession().handle(":controllers").text)
    """
)


def _blocks(text: str) -> list[str]:
    """The fenced code blocks of a Markdown text, without their fences."""
    parts = text.split("```")
    return [p.split("\n", 1)[1] for p in parts[1::2]]


def test_the_worked_example_in_the_docs_runs_as_written(site: Path, tmp_path: Path) -> None:
    """docs/controllers.md: its policy, its check's output and its run's printed line."""
    blocks = _blocks((ROOT / "docs" / "controllers.md").read_text(encoding="utf-8"))
    policy = next(b for b in blocks if b.startswith("robot pioneer2_edubot"))
    shown = next(b for b in blocks if b.startswith("$ cbdsl check keepout.cb"))
    script = next(b for b in blocks if "cbdsl.run(" in b)
    (tmp_path / "keepout.toml").write_text(WORLD.read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "keepout.cb").write_text(
        policy.replace("distance=1.0", "radius=1.0"), encoding="utf-8"
    )
    out = _python(site, "-m", "cbdsl", "check", "keepout.cb", cwd=tmp_path)
    assert out.returncode == 1 and out.stderr == shown.split("\n", 1)[1]
    (tmp_path / "keepout.cb").write_text(policy, encoding="utf-8")
    out = _python(site, "-c", script, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    expected = next(line for line in script.splitlines() if line.startswith("# converged"))
    assert out.stdout.strip() == expected.removeprefix("# ")
