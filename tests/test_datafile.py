"""TOML description files load into pydantic models with positioned errors."""

from __future__ import annotations

from typing import Literal

import pytest
from pydantic import BaseModel, ConfigDict, Field

from cbdsl.datafile import key_index, load_model, locate
from cbdsl.errors import CbdslIOError, DataFileError, RobotFileError


class _Joint(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    name: str
    lower: float = Field(le=10)


class _Doc(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    kind: Literal["differential", "holonomic"]
    joints: list[_Joint] = []
    sizes: dict[str, int] = {}


TEXT = """\
# a comment
kind = "differential"

[sizes]
a = 1
"b" = 2

[[joints]]
name = "j1"
lower = 1.0

[[joints]]
name = "j2"
lower = 99.0
"""


def test_key_index_knows_tables_keys_and_array_indices() -> None:
    idx = key_index(TEXT)
    assert idx[("kind",)][:2] == (2, 1)
    assert idx[("sizes",)][:2] == (4, 1)
    assert idx[("sizes", "b")][:2] == (6, 1)
    assert idx[("joints", 0, "name")][:2] == (9, 1)
    assert idx[("joints", 1, "lower")][:2] == (14, 1)
    span = locate(idx, ("joints", 1, "lower", "extra"), "f.toml")
    assert span is not None and span.line == 14


def write(tmp_path, text: str):
    p = tmp_path / "doc.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_valid_file_loads(tmp_path) -> None:
    doc = load_model(write(tmp_path, TEXT.replace("99.0", "2.0")), _Doc)
    assert doc.kind == "differential" and doc.joints[1].lower == 2.0


def test_error_points_at_the_key_and_names_it(tmp_path) -> None:
    p = write(tmp_path, TEXT)
    with pytest.raises(RobotFileError) as info:
        load_model(p, _Doc, RobotFileError)
    (d,) = info.value.diagnostics
    assert d.span is not None and (d.span.line, d.span.column) == (14, 1)
    assert d.message.startswith("joints[1].lower: ")
    assert f"{p}:14:1: error: joints[1].lower:" in info.value.render()


def test_literal_error_lists_the_choices(tmp_path) -> None:
    p = write(tmp_path, TEXT.replace('"differential"', '"tank"'))
    with pytest.raises(DataFileError) as info:
        load_model(p, _Doc)
    (d,) = [d for d in info.value.diagnostics if d.message.startswith("kind")]
    assert d.choices == ("differential", "holonomic")
    assert d.span is not None and d.span.line == 2


def test_every_problem_is_reported(tmp_path) -> None:
    p = write(tmp_path, "bogus = 1\n" + TEXT.replace('"differential"', '"tank"'))
    with pytest.raises(DataFileError) as info:
        load_model(p, _Doc)
    messages = [d.message for d in info.value.diagnostics]
    assert any(m.startswith("kind") for m in messages)
    assert any(m.startswith("joints[1].lower") for m in messages)
    assert any(m.startswith("bogus") for m in messages)


def test_malformed_toml_has_a_position(tmp_path) -> None:
    p = write(tmp_path, 'kind = "differential"\nx = = 3\n')
    with pytest.raises(DataFileError) as info:
        load_model(p, _Doc)
    assert info.value.span is not None and info.value.span.line == 2
    assert "malformed TOML" in str(info.value)


def test_nan_is_rejected_with_its_key(tmp_path) -> None:
    p = write(tmp_path, TEXT.replace("lower = 1.0", "lower = nan"))
    with pytest.raises(DataFileError) as info:
        load_model(p, _Doc)
    assert "joints[0].lower: must be a finite number" in str(info.value)
    assert info.value.span is not None and info.value.span.line == 10


def test_missing_file_is_an_io_error(tmp_path) -> None:
    with pytest.raises(CbdslIOError) as info:
        load_model(tmp_path / "nope.toml", _Doc)
    assert info.value.exit_code == 2
