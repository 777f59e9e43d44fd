"""Frozen parameter models whose direct construction raises a :class:`ParameterError`.

Grids and relaxation settings are built from code (the binder, the CLI, tests)
as often as from files. Pydantic's ``ValidationError`` must not reach a user, so
:class:`ValidatedModel` translates it at construction into one
:class:`~cbdsl.errors.ParameterError` naming the field, the problem and, where
pydantic knows them, the bounds. Models validated from a TOML file through
:func:`cbdsl.datafile.load_model` keep their positioned errors: ``model_validate``
does not pass through ``__init__``.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from cbdsl.errors import ParameterError

__all__ = ["ValidatedModel", "parameter_error"]


def parameter_error(exc: ValidationError, model: str) -> ParameterError:
    """One :class:`ParameterError` listing every problem pydantic found in ``model``."""
    problems = []
    for e in exc.errors(include_url=False):
        where = ".".join(str(p) for p in e["loc"]) or model
        message = e["msg"].removeprefix("Value error, ")
        problems.append(f"{where}: {message}")
    return ParameterError(f"invalid {model}: " + "; ".join(problems))


class ValidatedModel(BaseModel):
    """A frozen model with no extra keys; bad values raise :class:`ParameterError`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise parameter_error(exc, type(self).__name__) from None
