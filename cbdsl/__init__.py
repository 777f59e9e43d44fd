"""cbdsl: compose reactive robot controllers by the control basis method.

The pipeline runs one way, one folder a stage::

    syntax → binding → controllers/composition → scheduler → sim (backend) → report

This top-level module imports only light names (errors, spans). The running
API — :func:`load_policy`, :func:`run` and what they return (``docs/api.md``) —
and what adds a controller type — :class:`ControllerType`,
:func:`register_controller` (``docs/controllers.md``) — are exported lazily:
``import cbdsl`` loads none of it, and the heavy stages (pinocchio, numba,
pymunk) load only when a policy is bound or run.
"""

import importlib
from typing import Any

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


def _numba_cache_in_our_cache() -> None:
    """Numba's ``cache=True`` kernels are cached under :func:`cbdsl.paths.cache_dir`,
    not beside the package's sources (a run writes only inside ``--out`` and the cache)."""
    import os

    if "NUMBA_CACHE_DIR" in os.environ:
        return
    root = os.environ.get("CBDSL_CACHE_DIR")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(xdg, "cbdsl")
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(root, "numba")


_numba_cache_in_our_cache()

__version__ = "0.1.0"

__all__ = [
    "BindingError",
    "CbdslError",
    "CbdslIOError",
    "CbdslSyntaxError",
    "CheckError",
    "ControllerType",
    "DataFileError",
    "Diagnostic",
    "LoadedPolicy",
    "ParameterError",
    "RobotFileError",
    "Run",
    "RunSettings",
    "RunSummary",
    "Severity",
    "Span",
    "UsageError",
    "WorldFileError",
    "load_policy",
    "register_controller",
    "run",
]

#: Names served lazily, and the module each comes from: running a policy, adding a
#: controller type (``docs/controllers.md``).
_LAZY = {
    **dict.fromkeys(
        ("LoadedPolicy", "Run", "RunSettings", "RunSummary", "load_policy", "run"),
        "cbdsl.running",
    ),
    **dict.fromkeys(("ControllerType", "register_controller"), "cbdsl.binding"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cbdsl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
