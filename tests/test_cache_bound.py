"""The arm tables' cache: listed, sized, cleared, and bounded least recently used first."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from cbdsl.cli.app import main
from cbdsl.cspace import ArmLookup
from cbdsl.cspace.arm_cache import (
    DEFAULT_LIMIT,
    cache_limit,
    list_tables,
    parse_size,
    prune_tables,
)
from cbdsl.errors import CbdslIOError
from cbdsl.fields.grid import GridSpec
from cbdsl.robot import load_robot


def grid(first: int, upper: float = math.pi) -> GridSpec:
    """A coarse thesis-arm grid; each ``first`` and ``upper`` makes different tables."""
    return GridSpec(cells=(first, 4, 4, 4, 2), lower=(0.0,) * 5, upper=(upper,) * 5)


@pytest.fixture(autouse=True)
def _private_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CBDSL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("CBDSL_CACHE_LIMIT", raising=False)


def age(lookup: ArmLookup, seconds_ago: float) -> None:
    meta = Path(os.environ["CBDSL_CACHE_DIR"]) / "armlut" / lookup.key / "meta.json"
    st = meta.stat()
    os.utime(meta, (st.st_atime, st.st_mtime - seconds_ago))


def test_sizes_parse_in_powers_of_1024() -> None:
    assert parse_size("2048") == 2048
    assert parse_size("500M") == 500 << 20
    assert parse_size("1.5GiB") == 3 << 29
    assert parse_size(" 4g ") == 4 << 30
    with pytest.raises(CbdslIOError, match="is not a size"):
        parse_size("lots")


def test_the_bound_defaults_and_is_set_by_the_environment(monkeypatch) -> None:
    assert cache_limit() == DEFAULT_LIMIT == 4 << 30
    monkeypatch.setenv("CBDSL_CACHE_LIMIT", "64M")
    assert cache_limit() == 64 << 20


def test_storing_a_table_removes_the_least_recently_used_beyond_the_bound(monkeypatch) -> None:
    robot = load_robot("pioneer2_edubot")
    a, b = ArmLookup.build(robot, grid(8)), ArmLookup.build(robot, grid(8, 3.0))
    age(a, 300.0)
    age(b, 200.0)
    assert ArmLookup.build(robot, grid(8)).loaded  # a load is a use: a is now the newest
    sizes = {t.key: t.nbytes for t in list_tables()}
    assert set(sizes) == {a.key, b.key} and sizes[a.key] == sizes[b.key]
    monkeypatch.setenv("CBDSL_CACHE_LIMIT", str(2 * sizes[a.key] + 1000))
    c = ArmLookup.build(robot, grid(8, 3.1))  # over the bound: b, the least recently used, goes
    assert [t.key for t in list_tables()] == [c.key, a.key]
    monkeypatch.setenv("CBDSL_CACHE_LIMIT", "1")
    d = ArmLookup.build(robot, grid(6))  # the table just stored stays, alone
    assert [t.key for t in list_tables()] == [d.key]
    assert ArmLookup.build(robot, grid(6)).loaded


def test_prune_keeps_what_it_is_told_to() -> None:
    robot = load_robot("pioneer2_edubot")
    a, b = ArmLookup.build(robot, grid(8)), ArmLookup.build(robot, grid(10))
    age(b, 100.0)
    removed = prune_tables(0, keep=(b.key,))
    assert [t.key for t in removed] == [a.key]
    assert [t.key for t in list_tables()] == [b.key]


def test_cache_cli_lists_sizes_and_clears(capsys) -> None:
    robot = load_robot("pioneer2_edubot")
    a, b = ArmLookup.build(robot, grid(8)), ArmLookup.build(robot, grid(10))
    age(a, 100.0)
    assert main(["cache", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["key"] for r in rows] == [b.key, a.key]
    assert rows[0]["robot"] == "pioneer2_edubot" and rows[0]["cells"] == [10, 4, 4, 4, 2]
    assert main(["cache", "list"]) == 0
    out = capsys.readouterr().out
    assert "2 tables" in out and b.key[:12] in out and "10 × 4 × 4 × 4 × 2" in out
    assert main(["cache", "size", "--json"]) == 0
    size = json.loads(capsys.readouterr().out)
    assert size == {"tables": 2, "bytes": sum(r["bytes"] for r in rows), "limit": DEFAULT_LIMIT}
    assert main(["cache", "clear", a.key[:10]]) == 0
    assert "removed 1 table" in capsys.readouterr().out
    assert [t.key for t in list_tables()] == [b.key]
    assert main(["cache", "clear"]) == 0
    assert list_tables() == []
    assert not ArmLookup.build(robot, grid(10)).loaded


def test_a_bad_bound_is_a_usage_error(monkeypatch, capsys) -> None:
    monkeypatch.setenv("CBDSL_CACHE_LIMIT", "huge")
    assert main(["cache", "size"]) == 2
    assert "CBDSL_CACHE_LIMIT='huge' is not a size" in capsys.readouterr().err
