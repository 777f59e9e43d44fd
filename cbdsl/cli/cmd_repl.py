"""``cbdsl repl [POLICY]``: build compositions interactively, checked as they are typed.

    $ cbdsl repl --world experiment2
    cb> move(to) = H^<Base>φ(to) ◁ H^<Manip>φ(stow)
    cb> move(pickup) ⇌ H^<Manip>φ(grasp) → G^<Gripper>φ(close)
    cb> :run --max-time 120

With a POLICY file the session starts from it (as ``:load``). Piped input is
read as a script (exit status 1 if any input is rejected). See ``docs/repl.md``.
"""

from __future__ import annotations

import argparse

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("repl", help="build and run compositions interactively")
    p.add_argument("policy", nargs="?", help="start from this policy file (.cb)")
    p.add_argument("--robot", default="pioneer2_edubot", help="robot (default pioneer2_edubot)")
    p.add_argument("--world", default="experiment1", help="world (default experiment1)")
    p.add_argument("--ascii", action="store_true", help="echo compositions in ASCII")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from cbdsl.repl.console import run_console
    from cbdsl.repl.session import ReplSession

    session = ReplSession(args.robot, args.world, ascii=args.ascii)
    problems = session.problems()
    if problems:
        print(f"{problems}\ncbdsl repl: cannot start with this robot and world", file=sys.stderr)
        return 2
    if args.policy is not None:
        reply = session.handle(f":load {_quote(args.policy)}")
        if not reply.ok:
            print(reply.text, file=sys.stderr)
            return 1
    return run_console(session)


def _quote(path: str) -> str:
    import shlex

    return shlex.quote(path)
