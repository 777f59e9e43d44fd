"""A few hundred fuzz cases of each kind (``fuzz/``), run against the real CLI in a worker.

The campaigns' figures (10,000+ inputs) are in docs/benchmarks.md; these cases are the
regression guard: fixed seeds, so the same inputs on every run. A case fails on a
traceback, exit 70, a signal, a hang (60 s) or an error about a file's content
that points at no line. Failures that belong to parts of cbdsl other than the
data files and the REPL are listed in ``ELSEWHERE`` with their owner, so that
this test still fails on anything new.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fuzz.generators import case
from fuzz.runner import Worker, run_cases

#: Cases per kind in the suite (kinds that build Pinocchio models cost more).
COUNTS = {
    "world": 200,
    "robot": 150,
    "urdf": 100,
    "scale": 150,
    "repl": 100,
    "policy": 150,
    "cli": 100,
}
SEED = 20261222

#: Known failures outside this suite's subject, by kind and class: (pattern, owner).
ELSEWHERE: dict[tuple[str, str], tuple[str, str]] = {}


@pytest.fixture(scope="module")
def worker(tmp_path_factory: pytest.TempPathFactory):
    w = Worker(cache_dir=tmp_path_factory.mktemp("cache"))
    yield w
    w.close()


@pytest.mark.parametrize("kind", list(COUNTS))
def test_fuzz_cases_behave(kind: str, worker: Worker, tmp_path: Path) -> None:
    cases = [case(SEED, kind, i) for i in range(COUNTS[kind])]
    bad = []
    for result in run_cases(cases, worker, tmp_path):
        if result.failure is None:
            continue
        known = ELSEWHERE.get((kind, result.failure))
        seen = f"{' '.join(result.case.argv)}\n{result.outcome.stderr}"
        if known and re.search(known[0], seen, re.M):
            continue
        bad.append((result.failure, result.case.argv, result.case.note, result.outcome.stderr))
    assert not bad, bad[:3]


def test_the_oracle_tells_each_failure() -> None:
    from fuzz.oracle import Outcome, judge

    located = "w.toml:3:1: error: start.base: Field required\n"
    assert judge(Outcome(rc=1, stderr=located), about_content=True) is None
    assert judge(Outcome(rc=1, stderr="w.toml: error: start: bad\n"), about_content=True) == (
        "unlocated"
    )
    assert judge(Outcome(rc=1, stderr="error: no\n"), about_content=True, empty_file=True) is None
    assert judge(Outcome(rc=1, stderr="error: no\n"), about_content=False) is None
    assert judge(Outcome(rc=70, stderr="cbdsl: internal error: X"), about_content=False) == (
        "internal"
    )
    assert judge(Outcome(rc=-11), about_content=False) == "signal"
    assert judge(Outcome(rc=None), about_content=False) == "hang"
    assert judge(Outcome(rc=1, traceback="Traceback ..."), about_content=False) == "traceback"


def test_cases_are_the_same_for_the_same_seed() -> None:
    for kind in COUNTS:
        assert case(SEED, kind, 7) == case(SEED, kind, 7)
        assert any(case(SEED, kind, i) != case(SEED + 1, kind, i) for i in range(10))
