"""``cbdsl cache list|size|clear``: the arm lookup tables kept on disk.

``list`` prints every table (key, robot, joint grid, size, last use), most
recently used first; ``size`` the total against the bound
(:func:`~cbdsl.cspace.arm_cache.cache_limit`, ``$CBDSL_CACHE_LIMIT``); ``clear``
removes every table, or those whose key starts with one of the given prefixes;
``prune`` applies the bound now (it is applied after every table a run stores).
``--json`` prints the same as JSON. The tables live under ``$CBDSL_CACHE_DIR``
(default ``~/.cache/cbdsl``), in ``armlut/``.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("cache", help="list, size or clear the arm lookup tables on disk")
    csub = p.add_subparsers(dest="cache_command", metavar="ACTION", parser_class=type(p))
    csub.required = True
    ls = csub.add_parser("list", help="every stored table, most recently used first")
    ls.add_argument("--json", action="store_true", help="print JSON")
    ls.set_defaults(handler=run_list)
    size = csub.add_parser("size", help="the cache's size and its bound")
    size.add_argument("--json", action="store_true", help="print JSON")
    size.set_defaults(handler=run_size)
    clear = csub.add_parser("clear", help="remove stored tables (all, or by key prefix)")
    clear.add_argument("keys", nargs="*", metavar="KEY", help="key prefixes (default: every table)")
    clear.set_defaults(handler=run_clear)
    prune = csub.add_parser("prune", help="remove least recently used tables down to the bound")
    prune.set_defaults(handler=run_prune)


def _mib(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n < 2**30 else f"{n / 2**30:.2f} GiB"


def _row(t: Any) -> dict[str, object]:
    return {
        "key": t.key,
        "robot": t.robot,
        "cells": list(t.cells),
        "bytes": t.nbytes,
        "used": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(t.used)),
    }


def _folder() -> str:
    from cbdsl.cspace.arm_cache import table_folder

    folder = table_folder("x")
    return str(folder.parent) if folder is not None else "(no cache folder)"


def run_list(args: argparse.Namespace) -> int:
    from cbdsl.cspace.arm_cache import list_tables

    tables = list_tables()
    if args.json:
        print(json.dumps([_row(t) for t in tables], indent=2))
        return 0
    print(f"{_folder()}: {len(tables)} table{'s' if len(tables) != 1 else ''}")
    grids = [" × ".join(map(str, t.cells)) or "?" for t in tables]
    w_robot = max((len(t.robot) for t in tables), default=0)
    w_grid = max((len(g) for g in grids), default=0)
    for t, grid in zip(tables, grids, strict=True):
        used = _row(t)["used"]
        print(
            f"  {t.key[:12]}  {t.robot:<{w_robot}}  {grid:<{w_grid}}  {_mib(t.nbytes):>10}"
            f"  used {used}"
        )
    return 0


def run_size(args: argparse.Namespace) -> int:
    from cbdsl.cspace.arm_cache import cache_limit, list_tables

    tables = list_tables()
    total, limit = sum(t.nbytes for t in tables), cache_limit()
    if args.json:
        print(json.dumps({"tables": len(tables), "bytes": total, "limit": limit}))
        return 0
    print(f"{_folder()}: {len(tables)} tables, {_mib(total)} (bound {_mib(limit)})")
    return 0


def run_clear(args: argparse.Namespace) -> int:
    from cbdsl.cspace.arm_cache import clear_tables

    removed = clear_tables(keys=args.keys)
    freed = sum(t.nbytes for t in removed)
    print(f"removed {len(removed)} table{'s' if len(removed) != 1 else ''}, {_mib(freed)}")
    return 0


def run_prune(args: argparse.Namespace) -> int:
    from cbdsl.cspace.arm_cache import cache_limit, prune_tables

    removed = prune_tables(cache_limit())
    freed = sum(t.nbytes for t in removed)
    print(f"removed {len(removed)} table{'s' if len(removed) != 1 else ''}, {_mib(freed)}")
    return 0
