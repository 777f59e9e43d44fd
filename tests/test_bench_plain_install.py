"""``cbdsl bench`` on a plain install: scipy and pyamg (the ``bench`` extra) absent.

A subprocess hides both behind a ``sys.meta_path`` finder that refuses them, then
lists every suite (importing each) and measures a base field with its
references: the figure is kept, the reference records are left out, and a note
says which packages are missing and which extra brings them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from cbdsl.bench import fields
from cbdsl.bench.record import BenchRecord
from cbdsl.bench.runner import SUITES

ROOT = Path(__file__).resolve().parents[1]

_HIDDEN = """
import importlib.abc, json, sys

class Hidden(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in ("scipy", "pyamg"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, Hidden())
for name in [m for m in sys.modules if m.partition(".")[0] in ("scipy", "pyamg")]:
    del sys.modules[name]

from cbdsl.cli.app import main

assert main(["bench", "--list"]) == 0
from cbdsl.bench import fields
from cbdsl.fields.scenarios import base_boxes

field, go = fields._cold(base_boxes())
go()
refs = fields.reference_times(field, 1e-8, 1)
records = fields.compared_records("fields.base", 1e-3, 2.0, refs)
print(json.dumps([r.model_dump() for r in records]))
print(json.dumps(sorted(m for m in sys.modules if m.partition(".")[0] in ("scipy", "pyamg"))))
"""


def test_bench_runs_without_scipy_and_pyamg() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", _HIDDEN], capture_output=True, text=True, env=env, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert "internal error" not in out.stderr + out.stdout
    lines = out.stdout.strip().splitlines()
    listed = [line.split()[0] for line in lines[:-2]]
    assert listed == [s.rsplit(".", 1)[-1] for s in SUITES]
    records = [BenchRecord(**r) for r in json.loads(lines[-2])]
    assert [r.name for r in records] == ["fields.base"]
    assert records[0].value == 1.0 and records[0].reference is None
    assert records[0].note is not None
    assert "scipy and pyamg not installed" in records[0].note
    assert "cbdsl[bench]" in records[0].note
    assert json.loads(lines[-1]) == []


def test_with_the_extra_the_references_run() -> None:
    assert fields.missing_references() is None
    records = fields.compared_records("x", 2e-3, None, {"scipy CG": 4e-3})
    assert [r.name for r in records] == ["x", "x vs scipy CG"]
    assert records[0].note is None and records[1].ratio == 0.5
