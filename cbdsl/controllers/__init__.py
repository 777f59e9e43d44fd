"""The control basis: the controller interface and the built-in controller types."""

from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status

__all__ = ["Controller", "Evaluation", "Observation", "Status"]
