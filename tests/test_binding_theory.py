"""Binding as a theory: deterministic, and check never lies to bind."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.binding.binder import bind
from cbdsl.binding.checks import check_with_binding
from cbdsl.composition.tree import leaves
from cbdsl.errors import CbdslError, CheckError, Severity
from cbdsl.syntax import parse_policy

ROOT = Path(__file__).resolve().parent.parent

ATOMS = [
    "H^<Base>φ(pickup)",
    "H^<Base>φ(start)",
    "H^<Base>φ(grasp)",
    "H^<Manip>φ(stow)",
    "H^<Manip>φ(carry)",
    "H^<Manip>φ(pickup)",
    "H^<Gripper>φ",
    "M^<Manip>φ",
    "M^<Base,Manip>φ",
    "M^<Base>φ",
    "G^<Gripper>φ(open)",
    "G^<Gripper>φ(close)",
    "G^<Arm>φ(open)",
]


def shape(bound) -> list:
    return [
        (s.label, [(type(c).__name__, c.label, tuple(c.outputs)) for c in leaves(s.tree)])
        for s in bound.steps
    ] + [list(bound.links), bound.mode, bound.retries]


_SHAPE_IN_A_FRESH_PROCESS = """
import json, sys
sys.path.insert(0, sys.argv[2])
from test_binding_theory import shape
from cbdsl.binding.binder import bind
from cbdsl.syntax import parse_policy
path = sys.argv[1]
policy = parse_policy(open(path, encoding="utf-8").read(), file=path)
print(json.dumps(shape(bind(policy)), default=str))
"""


@pytest.mark.parametrize("name", ["experiment1", "experiment2", "hierarchy"])
def test_binding_is_deterministic(name: str) -> None:
    """The same shape bound here and in a fresh interpreter, which shares no cached robot
    model, lookup table or map with this one (both read the on-disk table cache)."""
    path = ROOT / "policies" / f"{name}.cb"
    policy = parse_policy(path.read_text(encoding="utf-8"), file=str(path))
    here = json.loads(json.dumps(shape(bind(policy)), default=str))
    fresh = subprocess.run(
        [sys.executable, "-c", _SHAPE_IN_A_FRESH_PROCESS, str(path), str(ROOT / "tests")],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    assert json.loads(fresh.stdout) == here


expr = st.recursive(
    st.sampled_from(ATOMS),
    lambda inner: st.tuples(inner, st.sampled_from([" ◁ ", " ; "]), inner).map(
        lambda t: f"({t[0]}{t[1]}{t[2]})"
    ),
    max_leaves=3,
)


@settings(max_examples=25)
@given(
    steps=st.lists(expr, min_size=1, max_size=3),
    links=st.lists(st.sampled_from([" → ", " ⇌ "]), min_size=2, max_size=2),
)
def test_check_never_accepts_a_policy_that_fails_to_bind(steps, links) -> None:
    main = steps[0] + "".join(f"{links[i % 2]}{s}" for i, s in enumerate(steps[1:]))
    text = f"robot pioneer2_edubot\nworld experiment2\nmain = {main}\n"
    policy = parse_policy(text, file="t.cb")
    errors = [d for d in check_with_binding(policy) if d.severity is Severity.ERROR]
    if errors:
        with pytest.raises(CheckError):
            bind(policy)
        return
    try:
        bound = bind(policy)
    except CbdslError as exc:
        pytest.fail(f"check accepted {main!r} but binding failed: {exc.render()}")
    assert len(bound.steps) == len(steps)
