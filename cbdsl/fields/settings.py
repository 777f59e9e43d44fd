"""How a harmonic field is relaxed: ω, tolerance, sweep bound, boundary blend, memory.

Every bound is a pydantic field bound, so a bad value is refused when the
settings are made (a :class:`~cbdsl.errors.ParameterError` from code, a
positioned :class:`~cbdsl.errors.DataFileError` from a TOML file), never deep
inside a solver.
"""

from __future__ import annotations

import math

from pydantic import Field, field_validator

from cbdsl.fields.validated import ValidatedModel

__all__ = ["DEFAULT_MEMORY_BUDGET", "MIN_BLEND_WEIGHT", "RelaxSettings", "optimal_omega"]

#: Arrays of one field may use at most this much memory by default [bytes] (2 GiB).
DEFAULT_MEMORY_BUDGET = 2 * 1024**3

#: The smallest non-zero Dirichlet weight of a blend.
MIN_BLEND_WEIGHT = 1e-12


class RelaxSettings(ValidatedModel):
    """Parameters of the SOR relaxation of one harmonic field.

    ``omega``: the over-relaxation factor, in (0, 2) (SOR diverges outside it);
    ``None`` picks :func:`optimal_omega` for the grid (measured near the optimum
    for the thesis's base and arm grids, see ``docs/fields.md``).

    ``tol``: the relaxation stops once every relaxed cell's residual is at most
    ``tol`` times its value (a *relative* tolerance, so that cells far from the
    goal, whose values are tiny, are as accurate as the rest) and the field is
    complete (every reachable cell has a strictly descending neighbour).

    ``max_sweeps``: a bound on the sweeps of one relaxation, whatever happens.

    ``boundary_k``: the blend ``U = k·U_Dirichlet + (1 − k)·U_Neumann`` of thesis
    section 3.1.5.1; 1 is pure Dirichlet (flow normal to obstacles), 0 pure
    Neumann (flow tangential to them).

    ``memory_budget``: a grid whose arrays would need more is refused [bytes].
    """

    omega: float | None = Field(default=None, gt=0.0, lt=2.0)
    tol: float = Field(default=1e-9, ge=1e-14, lt=1.0)
    max_sweeps: int = Field(default=50_000, ge=1, le=10_000_000)
    boundary_k: float = Field(default=1.0, ge=0.0, le=1.0)
    memory_budget: int = Field(default=DEFAULT_MEMORY_BUDGET, gt=0)

    @field_validator("boundary_k")
    @classmethod
    def _blend_weight_representable(cls, k: float) -> float:
        if 0.0 < k < MIN_BLEND_WEIGHT:
            raise ValueError(
                f"a Dirichlet weight of {k:g} is below {MIN_BLEND_WEIGHT:g} and indistinguishable "
                "from 0 in float64; use 0 (pure Neumann) or a larger weight"
            )
        return k


def optimal_omega(cells: tuple[int, ...]) -> float:
    """SOR's optimal ω for the Laplacian on an empty box of ``cells``, Dirichlet all round.

    ``ω* = 2 / (1 + √(1 − μ²))`` with ``μ = (1/n) Σ cos(π/(n_k + 1))`` the Jacobi
    spectral radius (Young's theorem, valid for the red-black ordering). The thesis
    grids give 1.88 (49 × 49) and 1.65 (32 × 16 × 16 × 16 × 8).
    """
    mu = sum(math.cos(math.pi / (c + 1)) for c in cells) / len(cells)
    return 2.0 / (1.0 + math.sqrt(1.0 - mu * mu))
