"""What the Dask engine installs in the worker processes of the cluster it starts itself.

Imported only by :class:`cbdsl.sweep.engines.DaskEngine` (Dask is the optional
extra ``cbdsl[dask]``). A Ctrl-C on a terminal reaches every process of the
foreground job, the ``LocalCluster``'s workers too; they ignore it, as the
local pool's workers do, and the sweep's own process ends them. A cluster
reached with ``--scheduler`` is the user's, and is left as it is.
"""

from __future__ import annotations

import signal

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["IgnoreInterrupts"]


class IgnoreInterrupts(WorkerPlugin):
    """A worker plugin: the worker's process ignores SIGINT."""

    name = "cbdsl-ignore-interrupts"

    def setup(self, worker) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
