"""Benchmark suite ``syntax``: how fast policies parse and check, warm and from a cold process.

Figures (medians over repeated runs):

* ``syntax.parse_check.experiment2``: :func:`~cbdsl.syntax.parse_policy` then
  :func:`~cbdsl.syntax.check_policy` on the longest shipped policy
  (``policies/experiment2.cb``), warm. Target 2 ms. Reference: lark alone
  building its own parse tree (no typed nodes, no checks) from the same tokens
  with the same tables, in the same run.
* ``syntax.parse_check.atoms_1000_ops`` and ``syntax.parse_check.calls_1000_ops``
  (informational, no target): the same on generated policies of 1,000
  operators, every operand a full controller atom (Experiment 1's composition,
  250 times in sequence), or a call to a definition (as the thesis writes
  Experiment 2); same reference.
* ``syntax.check_large_40000_defs`` (informational): parse, check against the
  robot and world files, and render every diagnostic (one warning per unused
  definition) of a generated policy of 40,000 definitions, in process [s]. Its
  excerpts come from one line index, so the time grows with the file, not with
  the file times its diagnostics.
* ``syntax.check_cold``: ``python -m cbdsl check policies/experiment1.cb`` in a
  fresh process, process start included, after one untimed run that writes
  the bytecode (as an installed cbdsl has it). Target 0.35 s.
  Reference: the same interpreter doing nothing (``python -c pass``), in the
  same run.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cbdsl.bench.record import BenchRecord, median_time

__all__ = ["atom_policy", "call_policy", "definitions_policy", "run"]

_STEP = "M^<Base,Manip>φ ◁ H^<Base>φ(b{i}, hold=ee) ◁ (H^<Manip>φ(line) ; M^<Manip>φ)"
_HEADER = "robot pioneer2_edubot\nworld experiment2\n"


def atom_policy(operators: int = 1000) -> str:
    """A policy whose main is a sequence of Experiment-1 steps, ``operators`` operators in all.

    Each step holds three operators (◁ ◁ ;) and is joined to the next by → or
    ⇌; a gripper atom rounds the count off exactly. Written on one line, so
    that lark's own lexer (the reference) reads it too.
    """
    steps: list[str] = []
    count = -1
    while count + 4 <= operators:
        steps.append(_STEP.format(i=len(steps)))
        count += 4
    while count < operators:
        steps.append("G^<Gripper>φ(open)")
        count += 1
    links = ["⇌" if i % 3 == 0 else "→" for i in range(len(steps) - 1)]
    body = steps[0] + "".join(f" {op} {s}" for op, s in zip(links, steps[1:], strict=True))
    return f"{_HEADER}main = {body}\n"


def call_policy(operators: int = 1000) -> str:
    """Experiment 2 at scale: definitions, then ``operators + 1`` calls in one sequence."""
    defs = (
        "move(to, posture) = H^<Base>φ(to) ◁ H^<Manip>φ(posture)\n"
        "reach(goal) = H^<Manip>φ(goal)\n"
        "grip(action) = G^<Gripper>φ(action)\n"
    )
    calls = ["move(t{i}, stow)", "reach(g{i})", "grip(close)", "reach(carry)"]
    steps = [calls[i % 4].format(i=i) for i in range(operators + 1)]
    links = ["⇌" if i % 4 == 0 else "→" for i in range(operators)]
    body = steps[0] + "".join(f" {op} {s}" for op, s in zip(links, steps[1:], strict=True))
    return f"{_HEADER}{defs}main = {body}\n"


def definitions_policy(count: int = 40_000) -> str:
    """``count`` definitions of Experiment 1's composition and a main that uses the first."""
    defs = "".join(f"d{i} = H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)\n" for i in range(count))
    return f"robot pioneer2_edubot\nworld experiment1\n{defs}main = d0\n"


def _generated_name(kind: str, text: str) -> str:
    """``syntax.parse_check.KIND_N_ops``, N the operators in ``main`` (not the definitions)."""
    main = text[text.index("main = ") :]
    count = sum(main.count(op) for op in ("◁", ";", "→", "⇌"))
    return f"syntax.parse_check.{kind}_{count}_ops"


def _lark_tree(text: str) -> Callable[[], object]:
    """lark's parser alone building its own parse tree (no typed nodes, no checks) of ``text``.

    Fed the same tokens as cbdsl's parse (lark's own lexer does not know which
    line ends end a statement, nor comments).
    """
    from lark import Lark

    from cbdsl.syntax.grammar import OPTIONS, grammar_text
    from cbdsl.syntax.lexer import Lexeme, scan
    from cbdsl.syntax.parser import _scanner

    bare = Lark(grammar_text(), **OPTIONS)

    def parse() -> object:
        tokens = scan(text, _scanner()).tokens
        last = tokens[-1]
        # lark annotates feed_token for its own Token; it reads only the attributes a Lexeme has
        state: Any = bare.parse_interactive(None, "policy").parser_state
        for token in tokens:
            state.feed_token(token)
        end = Lexeme("$END", "", last.line, last.end_column, last.end_pos, last.end_pos)
        return state.feed_token(end, True)

    return parse


def _warm(name: str, text: str, repeats: int, target: float | None) -> BenchRecord:
    from cbdsl.syntax import check_policy, parse_policy

    def ours() -> None:
        check_policy(parse_policy(text))

    assert not check_policy(parse_policy(text))
    value = median_time(ours, repeats, warmup=2)
    reference = median_time(_lark_tree(text), repeats, warmup=2)
    return BenchRecord.compare(
        name,
        value,
        "s",
        target=target,
        reference="lark parse tree alone, same tokens",
        reference_value=reference,
    )


def _large(repeats: int) -> BenchRecord:
    from cbdsl.binding.checks import check_with_binding
    from cbdsl.syntax import parse_policy

    count = 40_000
    text = definitions_policy(count)

    def check_and_render() -> int:
        diagnostics = check_with_binding(parse_policy(text, file="large.cb"))
        return sum(len(d.render(text)) for d in diagnostics)

    diagnostics = check_with_binding(parse_policy(text, file="large.cb"))
    assert len(diagnostics) == count - 1  # every definition but d0 is unused
    return BenchRecord.compare(
        f"syntax.check_large_{count}_defs", median_time(check_and_render, repeats, warmup=0), "s"
    )


def _process_seconds(argv: list[str], runs: int, env: dict[str, str]) -> float:
    import statistics

    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        done = subprocess.run(argv, capture_output=True, check=False, env=env)
        times.append(time.perf_counter() - t0)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed: {done.stderr.decode(errors='replace')}")
    return statistics.median(times)


def _cold(runs: int) -> BenchRecord:
    """A fresh process as an installed cbdsl starts: with its bytecode written.

    Bytecode goes to a temporary folder (``PYTHONPYCACHEPREFIX``), so nothing is
    written beside the sources, even where ``PYTHONDONTWRITEBYTECODE`` is set.
    """
    import os
    import tempfile

    import cbdsl
    from cbdsl.paths import data_dir

    # the child must import this very cbdsl, wherever it was imported from
    root = str(Path(cbdsl.__file__).resolve().parent.parent)
    policy = str(Path(data_dir("policies")) / "experiment1.cb")
    argv = [sys.executable, "-m", "cbdsl", "check", policy]
    with tempfile.TemporaryDirectory(prefix="cbdsl-bench-pyc-") as pyc:
        env = {
            **{k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"},
            "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]),
            "PYTHONPYCACHEPREFIX": pyc,
        }
        _process_seconds(argv, 1, env)  # bytecode written, the files in the OS's cache
        _process_seconds([sys.executable, "-c", "pass"], 1, env)
        value = _process_seconds(argv, runs, env)
        floor = _process_seconds([sys.executable, "-c", "pass"], runs, env)
    return BenchRecord.compare(
        "syntax.check_cold",
        value,
        "s",
        target=0.35,
        reference="python -c pass",
        reference_value=floor,
    )


def run(quick: bool) -> list[BenchRecord]:
    """The suite's records; ``quick`` takes fewer repeats of the same sizes."""
    from cbdsl.paths import data_dir

    repeats = 7 if quick else 25
    shipped = (Path(data_dir("policies")) / "experiment2.cb").read_text(encoding="utf-8")
    atoms, calls = atom_policy(), call_policy()
    return [
        _warm("syntax.parse_check.experiment2", shipped, 4 * repeats, 0.002),
        _warm(_generated_name("atoms", atoms), atoms, repeats, None),
        _warm(_generated_name("calls", calls), calls, repeats, None),
        _large(1 if quick else 3),
        _cold(5 if quick else 9),
    ]
