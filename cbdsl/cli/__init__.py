"""The ``cbdsl`` command line: a thin shell over the library.

Importing this package is cheap: every subcommand module imports its heavy
dependencies (pinocchio, numba, pymunk) inside its handler, so ``cbdsl check``
and ``cbdsl fmt`` never pay for them.
"""

from cbdsl.cli.app import main

__all__ = ["main"]
