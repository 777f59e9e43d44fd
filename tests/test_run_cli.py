"""``cbdsl run``'s exit codes, option checks, destinations, progress display and --realtime."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cbdsl.cli.app import main
from cbdsl.repl.session import ReplSession

ROOT = Path(__file__).resolve().parents[1]
OPEN = "robot pioneer2_edubot\nworld open\nmain = G^<Gripper>φ(open)\n"
CLOSE = "robot pioneer2_edubot\nworld open\nmain = G^<Gripper>φ(close)\n"  # closes on nothing


def policy(tmp_path: Path, text: str = OPEN, name: str = "p.cb") -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def run(*args: str) -> int:
    return main(["run", *args, "--backend", "kinematic"])


# ------------------------------------------------------------------ exit codes


def test_exit_codes_say_converged_failed_timeout_and_bad_input(tmp_path, capsys) -> None:
    assert run(policy(tmp_path), "--max-time", "5") == 0
    assert run(policy(tmp_path, CLOSE), "--max-time", "5") == 3
    assert "failed" in capsys.readouterr().out
    slow = "robot pioneer2_edubot\nworld experiment1\nmain = M^<Manip>φ\n"
    assert run(policy(tmp_path, slow), "--max-time", "0.5", "--json") == 3
    (s,) = json.loads(capsys.readouterr().out)
    assert s["outcome"] == "timeout" and s["reason"] == "the run exceeded 0.5 s"
    bad = "robot pioneer2_edubot\nworld open\nmain = G^<Gripper>φ(ajar)\n"
    assert run(policy(tmp_path, bad)) == 1
    assert run(str(tmp_path / "missing.cb")) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("option", "value", "words"),
    [
        ("--max-time", "inf", "--max-time must be a number in (0, 86400] s (got inf)"),
        ("--max-time", "1e308", "--max-time must be a number in (0, 86400] s (got 1e+308)"),
        ("--max-time", "-1", "--max-time must be a number in (0, 86400] s (got -1.0)"),
        ("--max-time", "0", "--max-time must be a number in (0, 86400] s (got 0.0)"),
        ("--max-time", "nan", "--max-time must be a number in (0, 86400] s (got nan)"),
        ("--period", "0", "--period must be a number in [0.001, 1] s (got 0.0)"),
        ("--period", "nan", "--period must be a number in [0.001, 1] s (got nan)"),
        ("--period", "5", "--period must be a number in [0.001, 1] s (got 5.0)"),
        ("--period", "1e-9", "--period must be a number in [0.001, 1] s (got 1e-09)"),
        ("--seed", "-1", "--seed must be a whole number ≥ 0 (got -1)"),
    ],
)
def test_out_of_range_options_are_usage_errors(option, value, words, tmp_path, capsys) -> None:
    assert run(policy(tmp_path), option, value) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


@pytest.mark.parametrize("line", [":run --max-time -1", ":run --seed -1", ":run --period 5"])
def test_the_repl_refuses_the_same_values_cleanly(line: str) -> None:
    session = ReplSession("pioneer2_edubot", "experiment1")
    session.handle("G^<Gripper>φ(open)")
    reply = session.handle(line)
    option = line.split()[1]
    assert not reply.ok and f"{option} must be" in reply.text and "Traceback" not in reply.text


# ------------------------------------------------------------------ destinations


def _unwritable_folder(tmp_path: Path) -> Path:
    """A folder no file can be made in: /sys for root (it ignores permission bits), else 0o555."""
    if os.geteuid() == 0:
        return Path("/sys/cbdsl-test")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    return ro / "out"


def test_bad_destinations_fail_at_once_before_the_policy_is_read(tmp_path, capsys) -> None:
    """The policy does not even parse: an exit 2 about --out shows the check came first."""
    broken = policy(tmp_path, "robot pioneer2_edubot\nmain = ◁◁\n")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    cases = [
        (["--out", str(blocker)], "is a file, not a folder"),
        (["--out", "/proc/cbdsl-test"], "cannot write in /proc/cbdsl-test"),
        (["--out", str(_unwritable_folder(tmp_path))], "cannot write in"),
        (["--out", ""], "--out needs a folder name"),
        (["--plot", "/proc/cbdsl.png"], "--plot: cannot write in /proc"),
        (["--plot", str(tmp_path / "missing") + "/"], "--plot: no such folder"),
        (["--plot", str(tmp_path / "figure.txt")], "cannot tell the figure's format"),
        (["--plot", ""], "--plot needs a file name"),
    ]
    for args, words in cases:
        assert run(broken, *args) == 2, args
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err, (args, err)


def test_a_run_owns_its_folder(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    (out / "compare3").mkdir(parents=True)
    (out / "compare3" / "summary.json").write_text("{}")
    (out / "summary.json").write_text("{}")
    (out / "notes.txt").write_text("mine")
    assert run(policy(tmp_path), "--out", str(out)) == 2
    err = capsys.readouterr().err
    assert "is not empty (compare3, notes.txt, summary.json)" in err and "--force" in err
    assert run(policy(tmp_path), "--out", str(out), "--force", "--plot", str(out)) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "events.jsonl",
        "notes.txt",
        "plot.png",
        "report.html",
        "summary.json",
        "trajectory.csv",
    ]
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "summary.json").read_text())["outcome"] == "converged"
    assert (out / "plot.png").read_bytes()[:4] == b"\x89PNG"
    assert f"plot: {out / 'plot.png'}" in capsys.readouterr().out


# ------------------------------------------------------------------ progress and real time


def _in_a_pty(*args: str) -> tuple[int, str]:
    """Run ``cbdsl run ARGS`` with its stdout on a pseudo-terminal; its exit code and output."""
    import pty

    master, slave = pty.openpty()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "160", "TERM": "xterm"}
    command = [sys.executable, "-c", "from cbdsl.cli.app import entry; entry()", "run", *args]
    proc = subprocess.Popen(command, stdout=slave, stderr=subprocess.PIPE, cwd=ROOT, env=env)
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


def test_progress_shows_on_a_terminal_only(tmp_path, capsys) -> None:
    slow = policy(tmp_path, "robot pioneer2_edubot\nworld experiment1\nmain = M^<Manip>φ\n")
    args = (slow, "--backend", "kinematic", "--max-time", "3")
    code, shown = _in_a_pty(*args)
    assert code == 3
    assert "/3 s" in shown and "real time" in shown and "step 1: M^<Manip>φ" in shown
    code, quiet = _in_a_pty(*args, "--json")
    assert code == 3 and "real time" not in quiet and json.loads(quiet)[0]["outcome"] == "timeout"
    assert run(slow, "--max-time", "3") == 3  # stdout is not a terminal here
    assert "real time" not in capsys.readouterr().out


def test_realtime_paces_the_run_to_the_wall_clock(tmp_path, capsys) -> None:
    slow = policy(tmp_path, "robot pioneer2_edubot\nworld experiment1\nmain = M^<Manip>φ\n")
    assert run(slow, "--max-time", "1.5", "--realtime", "--json") == 3
    (s,) = json.loads(capsys.readouterr().out)
    assert s["realtime"] is True and s["sim_time_s"] == pytest.approx(1.5)
    assert s["wall_time_s"] - s["startup_s"] >= 1.45  # it slept to keep pace
    assert s["ticks"]["max_lag_s"] is not None
    assert 0 <= s["ticks"]["deadline_misses"] <= s["ticks"]["count"]
    assert run(slow, "--max-time", "1.5", "--json") == 3
    (fast,) = json.loads(capsys.readouterr().out)
    assert fast["realtime"] is False and fast["ticks"]["max_lag_s"] is None


def test_a_run_writes_its_report_and_bag_where_asked(tmp_path, capsys) -> None:
    """report.html in --out always, and at --report; --rosbag writes a bag that reads back."""
    from rosbags.highlevel import AnyReader

    out, report, bag = tmp_path / "out", tmp_path / "r.html", tmp_path / "bag"
    code = run(
        str(ROOT / "policies" / "experiment1.cb"),
        "--max-time",
        "0.5",
        "--out",
        str(out),
        "--report",
        str(report),
        "--rosbag",
        str(bag),
    )
    assert code == 3  # a 0.5 s run times out
    summary = json.loads((out / "summary.json").read_text())
    for page in (out / "report.html", report):
        text = page.read_text(encoding="utf-8")
        assert "plotly" in text and summary["label"] in text
    with AnyReader([bag]) as reader:
        topics = {c.topic for c in reader.connections}
        assert {"/joint_states", "/odom", "/tf"} <= topics
        ticks = sum(
            1 for _ in reader.messages([c for c in reader.connections if c.topic == "/odom"])
        )
    assert ticks == summary["ticks"]["count"]


def test_an_unwritable_report_fails_before_the_run(tmp_path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert (
        run(
            str(ROOT / "policies" / "experiment1.cb"),
            "--max-time",
            "0.5",
            "--report",
            str(blocker / "r.html"),
        )
        == 2
    )
    assert "--report" in capsys.readouterr().err
