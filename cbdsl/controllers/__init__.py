"""The control basis: the controller interface and the built-in controller types."""

from cbdsl.controllers.controller import Controller, Evaluation, Status

__all__ = ["Controller", "Evaluation", "Status"]
