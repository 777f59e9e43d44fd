"""The REPL: build a composition one statement at a time, checked as you type, and run it.

``cbdsl repl [POLICY] [--robot R] [--world W]`` starts one; :class:`ReplSession`
is the whole behaviour without a terminal (the tests drive it), and
:func:`run_console` wraps it in prompt_toolkit (history, completion) or, when
the input is not a terminal, reads one input per line for scripts.
"""

from cbdsl.repl.buffer import Buffer, Entry
from cbdsl.repl.commands import COMMANDS, Command, command_names, run_command
from cbdsl.repl.session import REPL_FILE, ReplSession, Reply, needs_more, statement_key

__all__ = [
    "Buffer",
    "COMMANDS",
    "Command",
    "Entry",
    "REPL_FILE",
    "ReplSession",
    "Reply",
    "command_names",
    "needs_more",
    "run_command",
    "statement_key",
]
