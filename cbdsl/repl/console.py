"""The REPL's terminal: prompt_toolkit when a person types, one input per line for scripts.

Interactive use gets line editing, a history kept across sessions (in the cache
folder, :func:`cbdsl.paths.cache_dir`), suggestions from that history, and tab
completion (:mod:`cbdsl.repl.completion`). An unfinished input (open brackets,
a trailing operator) continues on a ``...`` line. Ctrl-C drops the input being
typed or stops a ``:run``; Ctrl-D or ``:quit`` leaves.

Piped input (``cbdsl repl < session.txt``) is read the same way without the
terminal features (:func:`run_lines` has the line rules: those of a policy file,
and a ``:`` command always on a line of its own); replies go to standard output
and rejected inputs to standard error, and the exit status is 1 if any input was rejected, so a
session script works as a test.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any, TextIO

from cbdsl.repl.session import ReplSession, Reply, begins_with_operator, needs_more

if TYPE_CHECKING:
    from prompt_toolkit.history import History

__all__ = ["banner", "interactive", "run_console", "run_lines"]


def banner(session: ReplSession) -> str:
    robot, world = (session.header(k) for k in ("robot", "world"))
    return (
        f"cbdsl repl: {robot}, {world}. Type a composition, a definition, or :help; :quit to leave."
    )


def _safe_handle(session: ReplSession, text: str) -> Reply:
    """``session.handle`` with the CLI's boundary: a bug is reported and the session lives on."""
    try:
        return session.handle(text)
    except KeyboardInterrupt:
        return Reply("interrupted", ok=False)
    except Exception as exc:
        if os.environ.get("CBDSL_DEBUG"):
            raise
        return Reply(
            f"cbdsl: internal error: {type(exc).__name__}: {exc}\n"
            "  this is a bug in cbdsl; run again with CBDSL_DEBUG=1 for a traceback",
            ok=False,
        )


def run_lines(session: ReplSession, lines: Iterable[str], out: TextIO, err: TextIO) -> int:
    """Feed ``lines`` to the session as a script; 1 if any input was rejected, else 0.

    Statements end where they would in a policy file (:func:`needs_more`): a
    finished statement waits for the next line with anything on it, which goes on
    the same statement when it begins with an operator or ``@``. A line that
    begins with ``:`` is a command and always stands alone: it ends an unfinished
    statement before it (which is then reported), so one unclosed ``(`` cannot
    swallow the rest of a script, ``:quit`` included.
    """
    status = 0
    pending: list[str] = []  # the lines of an unfinished statement
    ready: str | None = None  # a finished statement that the next line may continue

    def feed(text: str) -> bool:
        nonlocal status
        reply = _safe_handle(session, text)
        if reply.text:
            print(reply.text, file=out if reply.ok else err, flush=True)
        status |= not reply.ok
        return reply.quit

    for raw in lines:
        line = raw.rstrip("\r\n")
        stripped = line.strip()
        if ready is not None:
            if not stripped or stripped.startswith("#"):
                continue  # as in a file: blank and comment lines between
            if begins_with_operator(line):
                pending, ready = [ready], None
            else:
                text, ready = ready, None
                if feed(text):
                    return status
        if stripped.startswith(":") and not pending:
            if feed(stripped):
                return status
            continue
        if stripped.startswith(":"):
            unfinished, pending = "\n".join(pending), []
            if feed(unfinished) or feed(stripped):
                return status
            continue
        pending.append(line)
        text = "\n".join(pending)
        if needs_more(text):
            continue
        pending = []
        if text.strip():
            ready = text
    for rest in (ready, "\n".join(pending)):
        if rest is not None and rest.strip() and feed(rest):
            break
    return int(status)


def _history() -> History:
    from prompt_toolkit.history import FileHistory, InMemoryHistory

    from cbdsl.paths import cache_dir

    try:
        folder = cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        return FileHistory(str(folder / "repl_history"))
    except OSError:
        return InMemoryHistory()


def interactive(
    session: ReplSession,
    write: Callable[[str], None],
    *,
    terminal_input: Any = None,
    terminal_output: Any = None,
    history: Any = None,
) -> int:
    """The prompt_toolkit loop (``terminal_input``/``terminal_output`` for tests); exit status."""
    from prompt_toolkit import PromptSession
    from prompt_toolkit.auto_suggest import AutoSuggestFromHistory

    from cbdsl.repl.completion import SessionCompleter

    prompt: PromptSession[str] = PromptSession(
        history=history if history is not None else _history(),
        completer=SessionCompleter(session),
        auto_suggest=AutoSuggestFromHistory(),
        complete_while_typing=False,
        input=terminal_input,
        output=terminal_output,
    )
    write(banner(session))
    last = ""  # the last statement entered: a line beginning with an operator goes on it
    while True:
        try:
            text = prompt.prompt("cb> ")
            while needs_more(text) and not text.lstrip().startswith(":"):
                text += "\n" + prompt.prompt("... ")
        except KeyboardInterrupt:
            continue
        except EOFError:
            return 0
        if last and begins_with_operator(text):
            text = f"{last}\n{text}"
        if text.strip() and not text.lstrip().startswith((":", "#")):
            last = text
        reply = _safe_handle(session, text)
        if reply.text:
            write(reply.text)
        if reply.quit:
            return 0


def run_console(
    session: ReplSession,
    stdin: TextIO | None = None,
    stdout: TextIO | None = None,
    stderr: TextIO | None = None,
) -> int:
    """Run the REPL on a terminal, or as a script when the input is not one."""
    stdin, stdout, stderr = stdin or sys.stdin, stdout or sys.stdout, stderr or sys.stderr
    if stdin.isatty() and stdout.isatty():
        return interactive(session, lambda text: print(text, file=stdout, flush=True))
    return run_lines(session, stdin, stdout, stderr)
