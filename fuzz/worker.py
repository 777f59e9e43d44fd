"""The worker process: runs cases in-process, one JSON line in, one JSON line out.

The parent (:mod:`fuzz.runner`) writes ``{"argv": […], "cwd": DIR, "stdin": TEXT}``
and reads ``{"rc": N, "stdout": …, "stderr": …, "traceback": …}``. A case that
kills the process (a signal) or never answers (a hang) is the parent's to see.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import sys
import time
import traceback

#: Address-space limit of the worker [bytes]: an unbounded allocation becomes a
#: MemoryError (an internal error) rather than the machine's swap.
MEMORY_LIMIT = 6 * 1024**3
#: How much of each stream is sent back.
KEEP = 4000


def run_one(request: dict) -> dict:
    from cbdsl.cli.app import main

    out, err = io.StringIO(), io.StringIO()
    tb = ""
    start = time.perf_counter()
    os.chdir(request["cwd"])
    stdin = sys.stdin
    sys.stdin = io.StringIO(request.get("stdin", ""))
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(request["argv"])
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
            except BaseException:
                rc = 1
                tb = traceback.format_exc()
    finally:
        sys.stdin = stdin
    return {
        "rc": rc,
        "stdout": out.getvalue()[:KEEP],
        "stderr": err.getvalue()[:KEEP],
        "traceback": tb[-KEEP:],
        "seconds": time.perf_counter() - start,
    }


def serve() -> None:
    with contextlib.suppress(ValueError, OSError):
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    os.environ.pop("CBDSL_DEBUG", None)
    channel = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # C code writing to fd 1 must not corrupt the channel either
    sys.stdout = sys.__stderr__  # nor stray prints
    import cbdsl.cli.app  # noqa: F401  (imported before the first case is timed)

    channel.write(json.dumps({"ready": True}) + "\n")
    for line in sys.stdin:
        reply = run_one(json.loads(line))
        channel.write(json.dumps(reply) + "\n")


if __name__ == "__main__":
    serve()
