"""The command line's error boundary: exit codes and no tracebacks."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cbdsl.cli.app import main


def test_no_command_is_a_usage_error(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2
    assert "cbdsl: error:" in capsys.readouterr().err


def test_unknown_command_is_a_usage_error(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["frobnicate"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice" in err and "Traceback" not in err


def test_unknown_bench_suite_lists_the_suites(capsys) -> None:
    assert main(["bench", "--only", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown benchmark suite 'nope'" in err and "Traceback" not in err


def test_console_script_runs_in_a_fresh_process() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "cbdsl", "bench", "--json", "--only"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    ok = subprocess.run([sys.executable, "-m", "cbdsl", "--help"], capture_output=True, text=True)
    assert ok.returncode == 0 and "bench" in ok.stdout
