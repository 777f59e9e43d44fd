"""The parser tables ship beside the grammar as JSON, are current, and are loaded, not built."""

from __future__ import annotations

import json

import pytest

from cbdsl.syntax import grammar
from cbdsl.syntax.parser import _BUILDER


def test_the_shipped_tables_were_made_from_this_grammar_and_lark() -> None:
    # fails after a change to the grammar (or lark) until the tables are written again:
    # python -c "from cbdsl.syntax.grammar import write_tables; write_tables()"
    document = grammar._shipped()
    assert document is not None
    assert document["grammar_sha256"] == grammar._stamp()["grammar_sha256"]


def test_the_parser_is_loaded_from_the_shipped_tables() -> None:
    assert grammar.lark_parser(_BUILDER).source_path == "<deserialized>"
    assert grammar.lark_parser(_BUILDER, False).source_path != "<deserialized>"


def test_tables_for_another_grammar_are_not_used(monkeypatch: pytest.MonkeyPatch) -> None:
    text = grammar.grammar_text()
    monkeypatch.setattr(grammar, "grammar_text", lambda: text + "\n// changed\n")
    assert grammar._shipped() is None


def test_the_tables_are_plain_json_that_round_trips() -> None:
    made = json.loads(grammar.tables(), object_hook=grammar._decode)
    assert {k: made[k] for k in ("grammar_sha256", "options", "lark")} == grammar._stamp()
    # state numbers are integer keys again after decoding
    states = made["data"]["parser"]["parser"]["states"]
    assert states and all(isinstance(k, int) for k in states)
