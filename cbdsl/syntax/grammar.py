"""The LALR parser built from ``grammar/cbdsl.lark``, once per process and cached on disk.

Building the LALR tables takes tens of milliseconds; lark's ``cache=`` option
pickles them into :func:`cbdsl.paths.cache_dir` so a fresh ``cbdsl check`` loads
them instead (the cache is keyed by the grammar text, the options and the lark
and Python versions, and lark rebuilds it when any of them change). When the
cache folder is not writable the tables are built in memory.

:func:`lark_parser` takes the rule callbacks (the tree builder of
:mod:`cbdsl.syntax.parser`) so that lark calls them as it reduces, with no
intermediate parse tree.
"""

from __future__ import annotations

import functools
import sys
from typing import Any

__all__ = ["GRAMMAR_FILE", "grammar_text", "lark_parser"]

#: The grammar's file name inside :func:`cbdsl.paths.data_dir` ``("grammar")``.
GRAMMAR_FILE = "cbdsl.lark"

#: The start symbols: a whole policy file, or one bare composition expression.
START_RULES = ("policy", "expression")


@functools.cache
def grammar_text() -> str:
    """The grammar source, read from the shipped ``grammar/`` folder."""
    from cbdsl.errors import CbdslIOError
    from cbdsl.paths import data_dir

    path = data_dir("grammar") / GRAMMAR_FILE
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CbdslIOError(f"cannot read the grammar {path}: {exc}") from None


def _cache_file() -> str | bool:
    import lark

    from cbdsl.paths import cache_dir

    try:
        folder = cache_dir()
    except OSError:
        return False
    version = f"{sys.version_info[0]}{sys.version_info[1]}"
    return str(folder / f"grammar-lark{lark.__version__}-py{version}.pickle")


@functools.cache
def lark_parser(transformer: Any) -> Any:
    """The ``lark.Lark`` LALR parser calling ``transformer``'s methods on each reduction.

    Cached per transformer object: the parser module builds it once per process.
    """
    from lark import Lark

    return Lark(
        grammar_text(),
        parser="lalr",
        lexer="basic",
        start=list(START_RULES),
        transformer=transformer,
        maybe_placeholders=False,
        propagate_positions=False,
        cache=_cache_file(),
    )
