"""Running cases in a worker subprocess, judging them, and keeping a resumable campaign."""

from __future__ import annotations

import contextlib
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from fuzz.generators import KINDS, ROOT, Case, about_content, case
from fuzz.oracle import FAILURES, Outcome, judge

__all__ = ["Campaign", "Worker", "run_cases"]

#: The longest a case may take [s] before it counts as a hang.
TIMEOUT = 60.0


class Worker:
    """One ``python -m fuzz.worker`` process, restarted after a crash or a hang."""

    def __init__(self, timeout: float = TIMEOUT, cache_dir: Path | None = None) -> None:
        self.timeout = timeout
        self.cache_dir = cache_dir
        self.proc: subprocess.Popen | None = None
        self.restarts = 0

    def _start(self) -> subprocess.Popen:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
        env.pop("CBDSL_DEBUG", None)
        if self.cache_dir is not None:
            env["CBDSL_CACHE_DIR"] = str(self.cache_dir)
        proc = subprocess.Popen(
            [sys.executable, "-m", "fuzz.worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=env,
            cwd=ROOT,
        )
        assert proc.stdout is not None
        line = self._read(proc, 300.0)
        if line is None or not json.loads(line).get("ready"):
            proc.kill()
            raise RuntimeError("the fuzz worker did not start")
        return proc

    @staticmethod
    def _read(proc: subprocess.Popen, timeout: float) -> str | None:
        assert proc.stdout is not None
        ready, _, _ = select.select([proc.stdout], [], [], timeout)
        if not ready:
            return None
        line = proc.stdout.readline()
        return line or None

    def run(self, request: dict) -> Outcome:
        if self.proc is None or self.proc.poll() is not None:
            self.proc = self._start()
        proc = self.proc
        assert proc.stdin is not None
        start = time.perf_counter()
        try:
            proc.stdin.write(json.dumps(request) + "\n")
            proc.stdin.flush()
        except BrokenPipeError:
            pass
        line = self._read(proc, self.timeout)
        if line is None:
            rc = proc.poll()
            if rc is None:  # still running: a hang
                proc.kill()
                proc.wait()
                self.proc, self.restarts = None, self.restarts + 1
                return Outcome(rc=None, seconds=time.perf_counter() - start)
            proc.wait()
            self.proc, self.restarts = None, self.restarts + 1
            return Outcome(rc=rc if rc < 0 else -abs(rc), seconds=time.perf_counter() - start)
        reply = json.loads(line)
        return Outcome(
            rc=int(reply["rc"]),
            stdout=reply["stdout"],
            stderr=reply["stderr"],
            traceback=reply["traceback"],
            seconds=float(reply["seconds"]),
        )

    def close(self) -> None:
        if self.proc is not None:
            with contextlib.suppress(OSError):
                self.proc.kill()
            self.proc.wait()
            self.proc = None


@dataclass(frozen=True)
class Result:
    case: Case
    outcome: Outcome
    failure: str | None


def _prepare(c: Case, root: Path) -> Path:
    folder = Path(tempfile.mkdtemp(prefix=f"{c.kind}-{c.index}-", dir=root))
    for name, data in c.files.items():
        (folder / name).write_bytes(data)
    with contextlib.suppress(OSError):
        os.mkfifo(folder / "fifo")
    return folder


def run_cases(cases: Iterable[Case], worker: Worker, scratch: Path) -> Iterator[Result]:
    """Run each case in its own folder under ``scratch`` and judge it."""
    for c in cases:
        folder = _prepare(c, scratch)
        try:
            outcome = worker.run({"argv": list(c.argv), "cwd": str(folder), "stdin": c.stdin})
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        fed = (".toml", ".cb")  # a data file or a policy: an empty one has nothing to locate
        empty = any(not data.strip() for name, data in c.files.items() if name.endswith(fed))
        failure = judge(outcome, about_content=c.kind in about_content, empty_file=empty)
        yield Result(c, outcome, failure)


@dataclass
class Campaign:
    """A resumable campaign: the next index of each kind and the totals, in ``state``."""

    seed: int
    state: Path
    kinds: tuple[str, ...] = tuple(KINDS)
    next_index: dict[str, int] = field(default_factory=dict)
    totals: Counter = field(default_factory=Counter)

    @classmethod
    def load(cls, seed: int, state: Path, kinds: tuple[str, ...]) -> Campaign:
        campaign = cls(seed, state, kinds)
        if state.is_file():
            data = json.loads(state.read_text(encoding="utf-8"))
            if data.get("seed") == seed:
                campaign.next_index = {k: int(v) for k, v in data["next"].items()}
                campaign.totals = Counter(data["totals"])
        return campaign

    def save(self) -> None:
        self.state.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.state.with_suffix(".tmp")
        record = {"seed": self.seed, "next": self.next_index, "totals": dict(self.totals)}
        tmp.write_text(json.dumps(record, indent=1), encoding="utf-8")
        os.replace(tmp, self.state)

    def _cases(self, budget: int) -> Iterator[Case]:
        for n in range(budget):
            kind = self.kinds[n % len(self.kinds)]
            index = self.next_index.get(kind, 0)
            self.next_index[kind] = index + 1
            yield case(self.seed, kind, index)

    def run(self, budget: int, worker: Worker, failures: Path, progress=None) -> Counter:
        """Run ``budget`` more cases; append each failure (with its inputs) to ``failures``."""
        failures.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="cbdsl-fuzz-") as scratch:
            for n, r in enumerate(run_cases(self._cases(budget), worker, Path(scratch)), 1):
                self.totals["inputs"] += 1
                self.totals[f"inputs:{r.case.kind}"] += 1
                if r.failure:
                    self.totals[r.failure] += 1
                    self.totals[f"{r.failure}:{r.case.kind}"] += 1
                    with failures.open("a", encoding="utf-8") as out:
                        record = {
                            "failure": r.failure,
                            "case": r.case.to_json(),
                            "rc": r.outcome.rc,
                            "stderr": r.outcome.stderr[-1500:],
                            "traceback": r.outcome.traceback[-1500:],
                        }
                        out.write(json.dumps(record) + "\n")
                if n % 50 == 0:
                    self.save()
                    if progress:
                        progress(self)
        self.save()
        return self.totals


def summary(totals: Counter) -> str:
    """One line of figures: inputs, then each failure class."""
    parts = [f"inputs {totals['inputs']}"] + [f"{name} {totals[name]}" for name in FAILURES]
    return ", ".join(parts)
