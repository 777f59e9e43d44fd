"""Bad parameters are refused at construction with clear, user-facing errors."""

from __future__ import annotations

import numpy as np
import pytest
from field_grids import unit_grid
from pydantic import BaseModel

from cbdsl.datafile import load_model
from cbdsl.errors import CbdslError, DataFileError, ParameterError
from cbdsl.fields import GridSpec, HarmonicField, RelaxSettings, estimate_bytes


@pytest.mark.parametrize(
    "kwargs,words",
    [
        ({"omega": 2.0}, "omega: Input should be less than 2"),
        ({"omega": 0.0}, "omega: Input should be greater than 0"),
        ({"omega": -1.0}, "omega"),
        ({"tol": 0.0}, "tol"),
        ({"tol": 1.5}, "tol"),
        ({"max_sweeps": 0}, "max_sweeps"),
        ({"boundary_k": 1.5}, "boundary_k"),
        ({"boundary_k": -0.1}, "boundary_k"),
        ({"boundary_k": 1e-300}, "indistinguishable from 0"),
        ({"memory_budget": 0}, "memory_budget"),
        ({"sor": 1.5}, "sor: Extra inputs are not permitted"),
    ],
)
def test_bad_settings_raise_parameter_errors(kwargs, words) -> None:
    with pytest.raises(ParameterError) as info:
        RelaxSettings(**kwargs)
    assert isinstance(info.value, CbdslError)
    assert words in str(info.value)


def test_settings_from_a_file_report_the_line(tmp_path) -> None:
    path = tmp_path / "relax.toml"
    path.write_text("tol = 1e-6\nomega = 2.5\n", encoding="utf-8")
    with pytest.raises(DataFileError) as info:
        load_model(path, RelaxSettings)
    diag = info.value.diagnostics[0]
    assert diag.span is not None and diag.span.line == 2 and "omega" in diag.message
    assert RelaxSettings.model_validate({"omega": 1.5}).omega == 1.5


class _Controller(BaseModel):
    """A file format that nests the field's models (as a binder's might)."""

    grid: GridSpec
    relax: RelaxSettings = RelaxSettings()


def test_nested_models_in_a_file_are_reported_at_their_key(tmp_path) -> None:
    path = tmp_path / "h.toml"
    path.write_text("[grid]\ncells = [10, 1]\nlower = [0, 0]\nupper = [1, 1]\n", encoding="utf-8")
    with pytest.raises(DataFileError) as info:
        load_model(path, _Controller)
    diag = info.value.diagnostics[0]
    assert diag.span is not None and diag.span.line == 1
    assert "at least 2 cells" in diag.message


@pytest.mark.parametrize(
    "kwargs",
    [
        {"cells": (), "lower": (), "upper": ()},
        {"cells": (10, 1), "lower": (0, 0), "upper": (1, 1)},
        {"cells": (10, 10), "lower": (0, 1), "upper": (1, 1)},
        {"cells": (10,) * 8, "lower": (0,) * 8, "upper": (1,) * 8},
        {"cells": (10, 10), "lower": (0,), "upper": (1, 1)},
    ],
    ids=["empty", "one cell", "empty range", "eight dimensions", "ranges mismatch"],
)
def test_empty_or_degenerate_grids_are_refused(kwargs) -> None:
    with pytest.raises(ParameterError):
        GridSpec(**kwargs)


def test_a_grid_over_the_memory_budget_is_refused_with_an_estimate() -> None:
    grid = unit_grid((100,) * 5)  # 10¹⁰ cells
    with pytest.raises(ParameterError) as info:
        HarmonicField(grid)
    message = str(info.value)
    assert "MiB" in message and "memory budget of 2,048 MiB" in message
    assert f"{estimate_bytes(grid, RelaxSettings()) / 2**20:,.0f} MiB" in message
    small = RelaxSettings(memory_budget=10 * 2**20)
    with pytest.raises(ParameterError):
        HarmonicField(unit_grid((100, 100, 100)), small)
    HarmonicField(unit_grid((20, 20)), small)  # fits


def test_masks_must_match_the_grid() -> None:
    field = HarmonicField(unit_grid((10, 12)))
    ok = np.zeros((10, 12), bool)
    with pytest.raises(ParameterError, match=r"shape \(12, 10\), but the grid is \(10, 12\)"):
        field.set_masks(np.zeros((12, 10), bool), ok)
    with pytest.raises(ParameterError, match="goal mask has shape"):
        field.set_masks(ok, np.zeros((10,), bool))
    with pytest.raises(ParameterError, match="boolean array, not float64"):
        field.set_masks(np.zeros((10, 12)), ok)


def test_queries_before_relaxing_are_clear_errors() -> None:
    field = HarmonicField(unit_grid((10, 10)))
    with pytest.raises(ParameterError, match="set the obstacle and goal masks"):
        field.relax()
    with pytest.raises(ParameterError, match="has no masks yet"):
        _ = field.status
    field.set_masks(np.zeros((10, 10), bool), np.eye(10, dtype=bool))
    with pytest.raises(ParameterError, match="has not been relaxed"):
        field.potential(np.array([0.5, 0.5]))
    field.relax()
    with pytest.raises(ParameterError, match="has 2 coordinates"):
        field.potential(np.array([0.5, 0.5, 0.5]))
    with pytest.raises(ParameterError, match="is not on the"):
        field.candidate_moves((10, 0))


def test_values_are_read_only() -> None:
    field = HarmonicField(unit_grid((8, 8)))
    field.set_masks(np.zeros((8, 8), bool), np.eye(8, dtype=bool))
    field.relax()
    for arr in (field.values, field.phi_values, field.u_values, field.log_values, field.status):
        with pytest.raises(ValueError):
            arr[0, 0] = 0
