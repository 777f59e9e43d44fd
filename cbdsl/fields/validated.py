"""Frozen parameter models whose direct construction raises a :class:`ParameterError`.

Grids and relaxation settings are built from code (the binder, the CLI, tests)
as often as from files. Pydantic's ``ValidationError`` must not reach a user, so
:class:`ValidatedModel` translates it at construction into one
:class:`ParameterValueError` (a :class:`~cbdsl.errors.ParameterError`) naming the
field, the problem and, where pydantic knows them, the bounds.

Validation from data keeps pydantic's errors, so that
:func:`cbdsl.datafile.load_model` can place them at the offending key:
``model_validate`` on the model itself raises the original ``ValidationError``;
a model nested in another model's data raises :class:`ParameterValueError`, which
is also a ``ValueError``, so pydantic reports it at the nested key.
"""

from __future__ import annotations

import contextvars
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from cbdsl.errors import ParameterError

__all__ = ["ParameterValueError", "ValidatedModel", "parameter_error"]

_VALIDATING = contextvars.ContextVar("cbdsl_fields_validating", default=False)


class ParameterValueError(ParameterError, ValueError):
    """Parameters a model refused; a ``ValueError`` too, for pydantic's nesting."""


def parameter_error(exc: ValidationError, model: str) -> ParameterValueError:
    """One error listing every problem pydantic found in ``model``."""
    problems = []
    for e in exc.errors(include_url=False):
        where = ".".join(str(p) for p in e["loc"]) or model
        message = e["msg"].removeprefix("Value error, ")
        problems.append(f"{where}: {message}")
    return ParameterValueError(f"invalid {model}: " + "; ".join(problems))


class ValidatedModel(BaseModel):
    """A frozen model with no extra keys; bad values raise :class:`ParameterError`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    def __init__(self, **data: Any) -> None:
        if _VALIDATING.get():
            super().__init__(**data)
            return
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise parameter_error(exc, type(self).__name__) from None

    @classmethod
    def model_validate(cls, obj: Any, **kwargs: Any) -> Any:
        """Pydantic's validation, raising pydantic's ``ValidationError`` (for file loaders)."""
        token = _VALIDATING.set(True)
        try:
            return super().model_validate(obj, **kwargs)
        finally:
            _VALIDATING.reset(token)
