"""cbdsl's fuzzers: hostile robot files, world files, URDFs, policies, REPL scripts and
command lines, run against the real CLI.

Every case is generated from ``(seed, kind, index)`` alone, so a campaign is
reproducible and resumable (:mod:`fuzz.runner` keeps the next index per kind in a
state file). Cases run in a worker subprocess (:mod:`fuzz.worker`) that calls
``cbdsl.cli.app.main`` in-process, one case after another, so a crash (a signal)
or a hang (60 s) costs one restart, not the campaign. :mod:`fuzz.oracle` says
what counts as a failure: a Python traceback, exit 70 (an internal error), a
signal, a hang, or an error about a file's content that points at no line.

    python3 tasks.py fuzz --budget 10000          # or: python -m fuzz --budget 10000
"""
