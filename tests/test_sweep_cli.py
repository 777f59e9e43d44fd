"""``cbdsl sweep`` on the command line: usage errors, Ctrl-C and resume, the progress bar."""

from __future__ import annotations

import csv
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cbdsl.cli.app import main

ROOT = Path(__file__).resolve().parents[1]
POLICY = "robot pioneer2_edubot\nworld open\nmain = H^<Manip>φ(front)\n"
SPEC = """description = "a knock"
[[knock]]
time = [1.0, 2.0]
delta = [-0.1, 0.1]
"""


@pytest.fixture
def inputs(tmp_path: Path) -> tuple[str, str]:
    (tmp_path / "reach.cb").write_text(POLICY, encoding="utf-8")
    (tmp_path / "knock.toml").write_text(SPEC, encoding="utf-8")
    return str(tmp_path / "reach.cb"), str(tmp_path / "knock.toml")


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "160", "TERM": "xterm"}


def _command(*args: str) -> list[str]:
    return [sys.executable, "-c", "from cbdsl.cli.app import entry; entry()", "sweep", *args]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--seeds", "0"], "--seeds must be a whole number ≥ 1 (got 0)"),
        (["--seeds", "1", "--jobs", "0"], "--jobs must be a whole number ≥ 1 (got 0)"),
        (["--seeds", "1", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --engine dask"),
        (["--seeds", "1", "--max-time", "nan"], "--max-time must be a number"),
        (["--seeds", "1", "--world", "open", "--world", "open"], "--world names the same"),
    ],
)
def test_usage_errors_exit_2(inputs, tmp_path: Path, capsys, args, words) -> None:
    code = main(["sweep", inputs[0], *args, "--out", str(tmp_path / "out")])
    assert code == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_used_folder_is_refused_with_a_hint(inputs, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["sweep", inputs[0], "--seeds", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and "--resume" in err
    assert (out / "notes.txt").read_text() == "mine"


def test_a_missing_spec_is_an_io_error(inputs, tmp_path: Path, capsys) -> None:
    code = main(
        [
            "sweep",
            inputs[0],
            "--seeds",
            "1",
            "--perturb",
            str(tmp_path / "none.toml"),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert code == 2
    assert "none.toml" in capsys.readouterr().err


def _complete(out: Path) -> list[Path]:
    runs = out / "runs"
    return [p for p in runs.iterdir() if (p / "row.json").exists()] if runs.is_dir() else []


@pytest.mark.parametrize(("engine", "jobs"), [("local", "1"), ("dask", "2")])
def test_ctrl_c_keeps_finished_rows_and_says_how_to_resume(
    inputs, tmp_path: Path, engine: str, jobs: str
) -> None:
    if engine == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / "out"
    args = [
        inputs[0],
        "--seeds",
        "12",
        "--perturb",
        inputs[1],
        "--max-time",
        "3",
        "--engine",
        engine,
        "--jobs",
        jobs,
        "--out",
        str(out),
    ]
    # its own process group, as a terminal's foreground job: Ctrl-C reaches the workers too
    proc = subprocess.Popen(
        _command(*args),
        cwd=ROOT,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        text=True,
    )
    deadline = time.monotonic() + 240
    while len(_complete(out)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "sweep interrupted" in err and "Traceback" not in err
    done = {p.name for p in _complete(out)}
    assert 2 <= len(done) < 12
    with (out / "sweep.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {r["id"] for r in rows} == done  # every finished run kept, nothing half-written
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".tmp-")]
    stats = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    assert stats["runs_done"] == len(done) and stats["complete"] is False
    (line,) = [ln for ln in err.splitlines() if "resume with:" in ln]
    words = shlex.split(line.split("resume with:", 1)[1])
    assert words[:2] == ["cbdsl", "sweep"] and words[-1] == "--resume"
    assert words[words.index("--engine") + 1] == engine
    words[words.index("--engine") + 1] = "local"  # a sweep resumes on any engine
    again = subprocess.run(
        _command(*words[2:]), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300
    )
    assert again.returncode == 0, again.stderr
    assert f"resuming: {len(done)} of 12 runs complete" in again.stderr
    with (out / "sweep.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["seed"]) for r in rows] == list(range(12))
    assert json.loads((out / "sweep.json").read_text(encoding="utf-8"))["complete"] is True


def _in_a_pty(*args: str) -> tuple[int, str]:
    """Run ``cbdsl sweep ARGS`` with its stdout on a pseudo-terminal; its exit code and output."""
    import pty

    master, slave = pty.openpty()
    proc = subprocess.Popen(
        _command(*args), stdout=slave, stderr=subprocess.PIPE, cwd=ROOT, env=_env()
    )
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=300), b"".join(chunks).decode("utf-8", "replace")


def test_the_progress_bar_shows_on_a_terminal_only(inputs, tmp_path: Path, capsys) -> None:
    args = (inputs[0], "--seeds", "3", "--perturb", inputs[1], "--max-time", "3", "--jobs", "1")
    code, shown = _in_a_pty(*args, "--out", str(tmp_path / "a"))
    assert code == 0
    assert "3/3" in shown and "of 3 succeeded" in shown and "left" in shown
    assert "pioneer2_edubot open policy:" in shown  # the summary after the bar
    code = main(["sweep", *args, "--json", "--out", str(tmp_path / "b")])
    assert code == 0
    printed = capsys.readouterr().out
    assert "left" not in printed and json.loads(printed)["runs_done"] == 3
