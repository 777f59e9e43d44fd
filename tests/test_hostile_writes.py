"""A run writes only inside --out and the cache folder."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from pathlib import Path

import cbdsl
from cbdsl.paths import data_dir


def _files(root: Path) -> dict[str, int]:
    out = {}
    for dirpath, _, names in os.walk(root):
        for name in names:
            path = Path(dirpath) / name
            with contextlib.suppress(OSError):
                out[str(path)] = path.stat().st_mtime_ns
    return out


def test_a_run_writes_only_inside_out_and_the_cache(tmp_path: Path) -> None:
    package = Path(cbdsl.__file__).resolve().parent
    watched = [package, data_dir("policies"), data_dir("robots")]
    before = {str(p): _files(p) for p in watched}
    work, tmp = tmp_path / "work", tmp_path / "tmp"
    for folder in (work, tmp):
        folder.mkdir()
    # the user's own cache folder (cbdsl.paths.cache_dir) is where the run may write
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("NUMBA_CACHE_DIR", None)
    policy = data_dir("policies") / "experiment1.cb"
    cmd = [sys.executable, "-c", "from cbdsl.cli.app import entry; entry()", "run", str(policy)]
    cmd += ["--backend", "kinematic", "--max-time", "1", "--out", str(tmp_path / "out")]
    done = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 3, done.stderr[-2000:]  # a 1 s run times out: exit code 3
    assert list(work.iterdir()) == [] and list(tmp.iterdir()) == []
    assert any((tmp_path / "out").iterdir())
    for root in watched:
        now = _files(Path(root))
        changed = sorted(p for p, t in now.items() if before[str(root)].get(p) != t)
        assert changed == [], changed[:5]
