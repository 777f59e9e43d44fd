"""What the report's plotly figures share: the run tuple, run colours, compact arrays.

A run is ``(label, bound policy, RunLog, summary dict)``. Arrays go into the
page as plotly.js typed-array specs (float32, base64), which keeps
``report.html`` small.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from typing import Any

import numpy as np

from cbdsl.report.log import RunLog

__all__ = ["RUN_COLOURS", "Run", "single_precision", "typed_array"]

#: One colour per run, the main run first.
RUN_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b")

#: (label, bound policy, log, summary) of one run.
Run = tuple[str, Any, RunLog, Mapping[str, Any]]


def typed_array(a: np.ndarray) -> dict:
    """A float array as plotly.js's typed-array spec (little-endian float32, base64)."""
    data = np.ascontiguousarray(np.asarray(a, dtype="<f4"))
    return {"dtype": "f4", "bdata": base64.b64encode(data.tobytes()).decode("ascii")}


def single_precision(spec: Any) -> Any:
    """``spec`` (a figure's JSON data) with every float64 typed array made float32, to halve it."""
    if isinstance(spec, dict):
        if spec.get("dtype") == "f8" and isinstance(spec.get("bdata"), str):
            a = np.frombuffer(base64.b64decode(spec["bdata"]), dtype="<f8")
            return {**typed_array(a), **({"shape": spec["shape"]} if "shape" in spec else {})}
        return {k: single_precision(v) for k, v in spec.items()}
    if isinstance(spec, list):
        return [single_precision(v) for v in spec]
    return spec
