"""The LALR parser for ``grammar/cbdsl.lark``, loaded from tables shipped beside the grammar.

Building the LALR tables takes tens of milliseconds, a fifth of a cold
``cbdsl check``. So the tables ship with the grammar, as JSON
(``grammar/cbdsl.tables.json``, lark's own ``memo_serialize`` form): plain
data, read with :func:`json.loads` and rebuilt into the parser by lark's
deserializer, which instantiates only lark's rule and terminal classes. Nothing
is read from a writable cache, and nothing is unpickled. The file records the
SHA-256 of the grammar text, the parser options and the lark version it was
made with; when any of them differs from what is running, the tables are
built in memory instead (correct, only slower), and
``tests/test_syntax_grammar.py`` fails until the file is made again::

    python -c "from cbdsl.syntax.grammar import write_tables; write_tables()"

(lark numbers its states in an order that depends on string hashing, so two
runs write different but equivalent files; the test compares parsers, not
bytes.)

:func:`lark_parser` takes the rule callbacks (the tree builder of
:mod:`cbdsl.syntax.parser`) so that lark calls them as it reduces, with no
intermediate parse tree.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path
from typing import Any

__all__ = ["GRAMMAR_FILE", "TABLES_FILE", "grammar_text", "lark_parser", "tables", "write_tables"]

#: The grammar's file name inside :func:`cbdsl.paths.data_dir` ``("grammar")``.
GRAMMAR_FILE = "cbdsl.lark"
#: The shipped parser tables, beside the grammar.
TABLES_FILE = "cbdsl.tables.json"

#: The options the parser is built with (the tables depend on them).
OPTIONS: dict[str, Any] = {
    "parser": "lalr",
    "lexer": "basic",
    "start": ["policy", "expression"],
    "maybe_placeholders": False,
    "propagate_positions": False,
}

#: How a dict with integer keys (lark's state and token numbers) is written in JSON.
_INT_KEYS = "#int-keys"


def _grammar_path() -> Path:
    from cbdsl.paths import data_dir

    return data_dir("grammar") / GRAMMAR_FILE


@functools.cache
def grammar_text() -> str:
    """The grammar source, read from the shipped ``grammar/`` folder."""
    from cbdsl.errors import CbdslIOError

    path = _grammar_path()
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CbdslIOError(f"cannot read the grammar {path}: {exc}") from None


def _stamp() -> dict[str, Any]:
    """What the tables were made from: grammar digest, options and lark version."""
    import lark

    digest = hashlib.sha256(grammar_text().encode("utf-8")).hexdigest()
    return {"grammar_sha256": digest, "options": OPTIONS, "lark": lark.__version__}


def _encode(value: Any) -> Any:
    if isinstance(value, dict):
        if any(not isinstance(k, str) for k in value):
            return {_INT_KEYS: [[k, _encode(v)] for k, v in value.items()]}
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_encode(v) for v in value]
    return value


def _decode(obj: dict[str, Any]) -> Any:
    if len(obj) == 1 and _INT_KEYS in obj:
        return {k: v for k, v in obj[_INT_KEYS]}
    return obj


def tables() -> str:
    """The parser tables of the running grammar and lark, as the JSON text that ships."""
    from lark import Lark
    from lark.grammar import Rule
    from lark.lexer import TerminalDef

    parser = Lark(grammar_text(), **OPTIONS)
    data, memo = parser.memo_serialize([TerminalDef, Rule])
    document = {**_stamp(), "data": _encode(data), "memo": _encode(memo)}
    return json.dumps(document, ensure_ascii=False, sort_keys=True, separators=(",", ":")) + "\n"


def write_tables() -> Path:
    """Rewrite the shipped tables from the grammar (after the grammar or lark changed)."""
    path = _grammar_path().with_name(TABLES_FILE)
    path.write_text(tables(), encoding="utf-8")
    return path


def _shipped() -> dict[str, Any] | None:
    """The shipped tables if they were made from this grammar, options and lark; else ``None``."""
    try:
        text = _grammar_path().with_name(TABLES_FILE).read_text(encoding="utf-8")
        document = json.loads(text, object_hook=_decode)
    except (OSError, ValueError):
        return None
    if not isinstance(document, dict):
        return None
    stamp = _stamp()
    if any(document.get(key) != value for key, value in stamp.items()):
        return None
    return document


@functools.cache
def lark_parser(transformer: Any, shipped: bool = True) -> Any:
    """The ``lark.Lark`` LALR parser calling ``transformer``'s methods on each reduction.

    From the shipped tables when they are current, else (or with ``shipped=False``)
    built from the grammar. Cached per transformer object: the parser module
    makes it once per process.
    """
    from lark import Lark

    document = _shipped() if shipped else None
    if document is not None:
        try:
            return Lark._load_from_dict(document["data"], document["memo"], transformer=transformer)
        except (KeyError, TypeError, ValueError, AttributeError):
            pass  # not tables lark can read: build them
    return Lark(grammar_text(), transformer=transformer, **OPTIONS)
