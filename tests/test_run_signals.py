"""SIGINT and SIGTERM at seeded random moments of a real ``cbdsl run``: its files stay whole."""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Seeded moments [s] after the run claimed its folder: some land while the policy is
#: bound, some while it runs (paced to the wall clock, so the run outlasts them all).
_RNG = random.Random(20261222)
CASES = [
    (sig, round(_RNG.uniform(*window), 2))
    for window in ((0.2, 2.0), (6.0, 10.0))  # early: while binding, likely; late: while running
    for sig in (signal.SIGINT, signal.SIGTERM)
]


def _start(out: Path) -> subprocess.Popen:
    command = [
        sys.executable,
        "-c",
        "from cbdsl.cli.app import entry; entry()",
        "run",
        "policies/experiment1.cb",
        "--backend",
        "kinematic",
        "--realtime",
        "--max-time",
        "600",
        "--out",
        str(out),
    ]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        command, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _wait_for(path: Path, proc: subprocess.Popen, limit: float = 120.0) -> None:
    began = time.monotonic()
    while not path.is_dir():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - began < limit, "the run never claimed its folder"
        time.sleep(0.05)


@pytest.mark.parametrize(("signum", "after"), CASES, ids=[f"{s.name}@{t}s" for s, t in CASES])
def test_a_signal_leaves_valid_files_marked_interrupted(signum, after, tmp_path) -> None:
    out = tmp_path / "out"
    proc = _start(out)
    try:
        _wait_for(out, proc)
        time.sleep(after)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signum, err
    assert "Traceback" not in err
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["outcome"] == "interrupted" and s["signal"] == signum.name
    assert s["reason"] == f"interrupted by {signum.name}"
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporary files
    if s["ticks"]["count"] == 0:  # it came while the policy was bound or the simulator built
        assert all(step["outcome"] == "interrupted" for step in s["steps"])
        return
    rows = list(csv.reader((out / "trajectory.csv").open(encoding="utf-8")))
    assert len(rows) == 1 + s["ticks"]["count"]
    assert {len(r) for r in rows} == {len(rows[0])}
    times = [float(r[0]) for r in rows[1:]]
    assert times == sorted(times) and times[-1] <= s["sim_time_s"]
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert events[0]["kind"] == "start"
    assert s["steps"][-1]["outcome"] == "interrupted"
    # (a signal noted while the first tick compiled a kernel ends the run at t = 0)
    assert s["sim_time_s"] >= 0 and s["robot"] == "pioneer2_edubot"


def test_a_signal_inside_a_compiler_callback_is_noted_and_raised_between_ticks() -> None:
    """Python swallows (and prints) an exception raised inside a C callback such as
    numba's compiler: there the handler only notes the signal, and the run's next tick
    raises it."""
    import types

    from cbdsl.running import interrupt

    def frame_in(path: str) -> types.FrameType:
        namespace: dict = {}
        code = compile("import sys\nf = sys._getframe()", path, "exec")
        exec(code, namespace)
        return namespace["f"]

    numba_frame = frame_in(os.path.join("site-packages", "numba", "core", "compiler.py"))
    plain_frame = frame_in(os.path.join("cbdsl", "fields", "relax.py"))
    with interrupt.signals_interrupt():
        interrupt._handler(signal.SIGINT, numba_frame)  # noted, not raised
        with pytest.raises(interrupt.RunInterrupted) as info:
            interrupt.SignalWatch().on_tick(None)  # type: ignore[arg-type]
        assert info.value.exit_code == 130
        with pytest.raises(interrupt.RunInterrupted):
            interrupt._handler(signal.SIGTERM, plain_frame)
