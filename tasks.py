#!/usr/bin/env python3
"""Developer entry point; needs nothing but python3.

    python3 tasks.py demo     # Experiment 1 with its plot (out/experiment1/)
    python3 tasks.py test     # the full test suite (what CI runs; installs chromium if missing)
    python3 tasks.py lint     # ruff check + ruff format --check
    python3 tasks.py bench    # cbdsl bench (pass --quick, --json …)
    python3 tasks.py fuzz     # the fuzzers (pass --budget N, --seed S, --kinds …)
    python3 tasks.py scenarios [--count N] [--robots …] [--modes …] [--kinds …]
        [--backend kinematic|pymunk] [--seed S] [--out DIR] [--jobs J]
                              # generated worlds: the figures of docs/scenarios.md
    python3 tasks.py experiments [--only POLICY …] [--json]
                              # every shipped policy in every mode (docs/experiments.md)

Each task creates ``.venv`` in the checkout when it is missing, and installs the
project with its test extras into it whenever ``pyproject.toml`` changed since
the last install. Extra arguments go to the underlying tool (``pytest`` for test).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")
STAMP = VENV / ".cbdsl-installed"


def _say(msg: str) -> None:
    print(f"tasks.py: {msg}", file=sys.stderr, flush=True)


def ensure_env() -> None:
    """Create the venv and (re)install the project when pyproject.toml changed."""
    if not PY.exists():
        _say(f"creating {VENV}")
        venv.EnvBuilder(with_pip=True).create(VENV)
    want = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text().strip() == want:
        return
    _say("installing cbdsl and its dependencies into .venv (first run takes a few minutes)")
    pip = [str(PY), "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "install", "--upgrade", "pip"], check=True)
    subprocess.run([*pip, "install", "-e", f"{ROOT}[test]"], check=True)
    STAMP.write_text(want)


def run(*cmd: str) -> int:
    return subprocess.run(cmd, cwd=ROOT).returncode


#: The browser the report's tests drive (Debian's package; playwright is told its path).
CHROMIUM = Path("/usr/bin/chromium")


def ensure_chromium() -> None:
    """Install Debian's chromium for the browser tests when it is missing (needs root)."""
    if CHROMIUM.exists():
        return
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        _say(f"{CHROMIUM} is missing: install it (apt-get install chromium) for the report tests")
        return
    _say("installing chromium for the report's browser tests (apt-get)")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    subprocess.run(["apt-get", "update", "-q"], check=True, env=env)
    subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True, env=env)


def task_test(args: list[str]) -> int:
    ensure_chromium()
    # pytest exits 5 when it collected nothing; that is a failure for us too.
    return run(str(PY), "-m", "pytest", *args)


def task_lint(args: list[str]) -> int:
    rc = run(str(PY), "-m", "ruff", "check", *args, "cbdsl", "tests", "tasks.py")
    rc = rc or run(str(PY), "-m", "ruff", "format", "--check", "cbdsl", "tests", "tasks.py")
    rc = rc or run(str(BIN / "lint-imports"))  # the layer contracts in pyproject.toml
    return rc or run(str(PY), "-m", "mypy")  # settings and not-yet-clean modules: pyproject.toml


def task_bench(args: list[str]) -> int:
    return run(str(BIN / "cbdsl"), "bench", *args)


def task_demo(args: list[str]) -> int:
    """Experiment 1 (thesis 5.2.1): the hand holds a line while the base drives A → B.

    Runs the composition and, for comparison, the base controller alone (the
    thesis's "base without composition"); writes the logs and the figure to
    ``out/experiment1/``, replacing those of an earlier demo.
    """
    out = ROOT / "out" / "experiment1"
    cbdsl = str(BIN / "cbdsl")
    return run(
        cbdsl,
        "run",
        str(ROOT / "policies" / "experiment1.cb"),
        "--max-time",
        "40",
        "--out",
        str(out),
        "--force",  # the demo's folder is its own: run again, replace its files
        "--plot",
        str(out / "experiment1.png"),
        "--compare",
        "H^<Base>φ(B)",
        *args,
    )


def task_fuzz(args: list[str]) -> int:
    """The fuzzers (``fuzz/``): ``--budget N`` cases, resumable from ``out/fuzz/state.json``."""
    return run(str(PY), "-m", "fuzz", *args)


def task_scenarios(args: list[str]) -> int:
    """Generated worlds, targets and policies; prints the figures as JSON (docs/scenarios.md)."""
    return run(str(PY), "-m", "cbdsl.scenarios", *args)


def task_experiments(args: list[str]) -> int:
    """Every shipped policy in every subject-to mode: the table of docs/experiments.md."""
    return run(str(PY), "-m", "cbdsl.scenarios.shipped", *args)


TASKS = {
    "demo": task_demo,
    "test": task_test,
    "lint": task_lint,
    "bench": task_bench,
    "fuzz": task_fuzz,
    "scenarios": task_scenarios,
    "experiments": task_experiments,
}


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in TASKS:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    ensure_env()
    return TASKS[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
