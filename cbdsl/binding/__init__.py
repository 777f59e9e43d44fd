"""Binding: a checked policy + robot + world → bound controllers and composition trees.

A controller type is one :class:`ControllerType` (name, arity, keywords, static
checks, build); :func:`register_controller` adds one (``docs/controllers.md``).
"""

from cbdsl.binding.bound import Actuation, BoundPolicy, BoundStep
from cbdsl.binding.controller_type import (
    AtomSite,
    ControllerType,
    Task,
    name_keyword,
    number_keyword,
)
from cbdsl.binding.factories import (
    BindEnv,
    keyword,
    keyword_name,
    keyword_number,
    label_of,
    name_argument,
    resource_names,
)
from cbdsl.syntax.registry import register_controller

__all__ = [
    "Actuation",
    "AtomSite",
    "BindEnv",
    "BoundPolicy",
    "BoundStep",
    "ControllerType",
    "Task",
    "keyword",
    "keyword_name",
    "keyword_number",
    "label_of",
    "name_argument",
    "name_keyword",
    "number_keyword",
    "register_controller",
    "resource_names",
]
