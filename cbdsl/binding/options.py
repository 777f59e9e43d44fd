"""A policy's options (``option subject_to = …``, ``timeout``, ``retries``), checked."""

from __future__ import annotations

from dataclasses import dataclass

from cbdsl.composition.tree import Mode
from cbdsl.errors import Diagnostic
from cbdsl.syntax.ast import Name, Number, OptionDecl, Policy

__all__ = ["OPTIONS", "PolicyOptions", "policy_options"]

#: Options a policy may set, with what each takes.
OPTIONS = {
    "subject_to": "projection, search or nullspace",
    "timeout": "a positive number of seconds per step",
    "retries": "a whole number ≥ 0 of retries per ⇌ link",
}


@dataclass(frozen=True)
class PolicyOptions:
    """How ◁ restricts (``mode``), each step's time bound [s], and retries per ⇌ link."""

    mode: Mode = Mode.PROJECTION
    timeout: float | None = None
    retries: int = 3


def policy_options(policy: Policy) -> tuple[PolicyOptions, list[Diagnostic]]:
    """The policy's options, and a located error for each one that is wrong."""
    values: dict[str, object] = {}
    diags = []
    for s in policy.statements:
        if not isinstance(s, OptionDecl):
            continue
        key, v = s.key.text, s.value
        if key not in OPTIONS:
            diags.append(
                Diagnostic(
                    message=f"unknown option {key!r}", span=s.key.span, choices=tuple(OPTIONS)
                )
            )
            continue
        if key == "subject_to":
            modes = tuple(m.value for m in Mode)
            if not isinstance(v, Name) or v.text not in modes:
                message = "subject_to takes projection, search or nullspace"
                diags.append(Diagnostic(message=message, span=v.span, choices=modes))
                continue
            values["mode"] = Mode(v.text)
        elif key == "timeout":
            if not isinstance(v, Number) or not v.value > 0:
                diags.append(Diagnostic(message=f"timeout takes {OPTIONS['timeout']}", span=v.span))
                continue
            values["timeout"] = float(v.value)
        elif key == "retries":
            if not isinstance(v, Number) or not isinstance(v.value, int) or v.value < 0:
                diags.append(Diagnostic(message=f"retries takes {OPTIONS['retries']}", span=v.span))
                continue
            values["retries"] = int(v.value)
    return PolicyOptions(**values), diags  # type: ignore[arg-type]
