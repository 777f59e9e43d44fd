"""cbdsl: compose reactive robot controllers by the control basis method.

The pipeline runs one way, one folder a stage::

    syntax → binding → controllers/composition → scheduler → sim (backend) → report

This top-level module exports only light names (errors, spans); the heavy
stages (pinocchio, numba, pymunk) are imported from their own subpackages.
"""

from cbdsl.errors import (
    BindingError,
    CbdslError,
    CbdslIOError,
    CbdslSyntaxError,
    CheckError,
    DataFileError,
    Diagnostic,
    ParameterError,
    RobotFileError,
    Severity,
    UsageError,
    WorldFileError,
)
from cbdsl.source import Span

__version__ = "0.1.0"

__all__ = [
    "BindingError",
    "CbdslError",
    "CbdslIOError",
    "CbdslSyntaxError",
    "CheckError",
    "DataFileError",
    "Diagnostic",
    "ParameterError",
    "RobotFileError",
    "Severity",
    "Span",
    "UsageError",
    "WorldFileError",
]
