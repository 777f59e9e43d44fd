"""The registry of controller types and σ/τ symbols."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from cbdsl.binding import ControllerType
from cbdsl.syntax import parse_expression, register_controller, register_symbol
from cbdsl.syntax.registry import (
    _CONTROLLER_TYPES,
    _SPELLINGS,
    _SYMBOLS,
    controller_type,
    controller_type_names,
    resolve_symbol,
    symbol,
    symbol_names,
    symbol_spelling,
)


@pytest.fixture
def restore_registry():
    controller_type_names()  # the built-in types loaded, so that they are saved too
    saved = (dict(_CONTROLLER_TYPES), dict(_SYMBOLS), dict(_SPELLINGS))
    yield
    for table, old in zip((_CONTROLLER_TYPES, _SYMBOLS, _SPELLINGS), saved, strict=True):
        table.clear()
        table.update(old)


def test_builtins() -> None:
    assert controller_type_names() == ("G", "H", "M")
    h, m, g = controller_type("H"), controller_type("M"), controller_type("G")
    assert (h.min_resources, h.max_resources) == (1, 1)
    assert (m.min_resources, m.max_resources) == (1, None)
    assert (
        g.resource_count() == "exactly one resource"
        and m.resource_count() == "one or more resources"
    )
    assert "manipulability" in m.description
    assert controller_type("Q") is None
    assert symbol_names() == ("θ", "Θ", "x", "X", "θg")
    assert symbol("θg").ascii == "theta_g" and symbol("nope") is None


def _unbuildable(atom, env):
    raise AssertionError("not built in these tests")


def test_registering_a_type_makes_it_known_to_the_checker(restore_registry) -> None:
    from cbdsl.syntax import check_expression

    expr = parse_expression("F^<Base,Manip>φ")
    assert [d.message for d in check_expression(expr)] == ["unknown controller type 'F'"]
    info = ControllerType("F", "force control", _unbuildable, min_resources=2, max_resources=2)
    register_controller(info)
    assert controller_type("F") is info and "F" in controller_type_names()
    assert check_expression(expr) == []
    assert [d.message for d in check_expression(parse_expression("F^<Base>φ"))] == [
        "F binds exactly two resources, not 1"
    ]
    with pytest.raises(ValueError):
        register_controller(ControllerType("F", "again", _unbuildable))
    with pytest.raises(ValueError, match="already registered"):
        register_controller(ControllerType("H", "not the built-in", _unbuildable))
    register_controller(ControllerType("F", "replaced", _unbuildable), replace=True)
    assert controller_type("F").description == "replaced"


@pytest.mark.parametrize(
    "kwargs",
    [
        {"name": "2bad", "description": "x"},
        {"name": "ok", "description": "x", "min_resources": 0},
        {"name": "ok", "description": "x", "min_resources": 3, "max_resources": 2},
        {"name": "ok", "description": "x", "keywords": {"not a name": lambda k, s: None}},
    ],
)
def test_bad_types_are_refused(kwargs) -> None:
    with pytest.raises(ValueError):
        ControllerType(build=_unbuildable, **kwargs)


def test_registering_a_symbol(restore_registry) -> None:
    register_symbol("ψ", "psi", "a new sensor")
    assert resolve_symbol("psi_3") == ("ψ", "3")
    assert symbol_spelling("ψ", "3", ascii=True) == "psi_3"
    e = parse_expression("H^<B>φ[psi/ψ]")
    assert [s.name for s in (*e.signature.sigma, *e.signature.tau)] == ["ψ", "ψ"]
    with pytest.raises(ValueError):
        register_symbol("ω", "theta", "clashes with θ's spelling")
    with pytest.raises(ValueError):
        register_symbol("ω", "ωmega", "not ASCII")


def test_resolution_prefers_the_longest_known_spelling() -> None:
    assert resolve_symbol("theta_g_i") == ("θg", "i")
    assert resolve_symbol("θ_g") == ("θg", None)
    assert resolve_symbol("θ_gg") == ("θ", "gg")
    assert resolve_symbol("x__j") == ("x__j", None)
    assert resolve_symbol("thetax") == ("thetax", None)


def test_entry_points_are_listed_only_for_a_name_not_otherwise_known(monkeypatch) -> None:
    """Policies using only built-in types never read the installed packages' metadata."""
    from cbdsl.binding.checks import check_with_binding
    from cbdsl.source import read_source
    from cbdsl.syntax import parse_policy, registry

    listed = []

    def entry_points(*, group: str):
        listed.append(group)
        return ()

    monkeypatch.setattr(registry, "entry_points", entry_points)
    monkeypatch.setattr(registry, "_ENTRY_POINTS", None)
    path = Path(__file__).resolve().parents[1] / "policies" / "fetch.cb"
    found = check_with_binding(parse_policy(read_source(path), file=str(path)))
    assert [d.message for d in found if d.severity == "error"] == [] and listed == []
    assert controller_type("Q") is None and listed == ["cbdsl.controllers"]
    assert controller_type("Z") is None and listed == ["cbdsl.controllers"]  # listed once


def test_formatting_imports_no_controller_type() -> None:
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    script = (
        "import sys\n"
        "from cbdsl.cli.app import main\n"
        "assert main(['fmt', '--check', 'policies/fetch.cb']) == 0\n"
        "print(sorted(m for m in sys.modules if m.startswith('cbdsl.binding')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=root,
        env={**os.environ, "PYTHONPATH": str(root)},
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
