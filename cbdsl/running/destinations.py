"""Where a run's files go, checked before anything is simulated.

A run *owns* its output folder: :func:`claim_out_dir` refuses a folder that
holds anything unless ``force`` is given, and with ``force`` it first removes
cbdsl's own files from it (``trajectory.csv``, ``events.jsonl``,
``summary.json``, ``plot.png``, ``report.html``, the temporary files of interrupted writes) and
the ``compare*/`` subfolders of earlier comparison runs; anything else stays.
:func:`plot_destination` turns ``--plot`` into a file path (an existing
folder gets ``plot.png`` in it). Both make sure the place can be written —
a file in the way, a read-only folder or ``/proc`` is a
:class:`~cbdsl.errors.CbdslIOError` (exit 2) at once, not after the run.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path

from cbdsl.errors import CbdslIOError, UsageError

__all__ = ["OWN_FILES", "PLOT_SUFFIXES", "claim_out_dir", "plot_destination", "report_destination"]

#: The files a run writes into its folder (and ``--force`` removes).
OWN_FILES = ("trajectory.csv", "events.jsonl", "summary.json", "plot.png", "report.html")
#: The figure formats ``--plot`` writes (matplotlib's, by the file's suffix).
PLOT_SUFFIXES = (".png", ".pdf", ".svg")

_COMPARE = re.compile(r"compare\d+")
_TEMP = re.compile(r"\.(trajectory\.csv|events\.jsonl|summary\.json|plot\.png)\..*")


def _writable(folder: Path, what: str) -> None:
    """Create ``folder`` (and its parents) and write a probe file in it, or fail clearly."""
    if folder.exists() and not folder.is_dir():
        raise CbdslIOError(f"{what}: {folder} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".cbdsl-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise CbdslIOError(f"{what}: cannot write in {folder}: {exc.strerror or exc}") from None


def _own(entry: Path) -> bool:
    if entry.is_dir():
        return bool(_COMPARE.fullmatch(entry.name))
    return entry.name in OWN_FILES or bool(_TEMP.fullmatch(entry.name))


def _clear(folder: Path) -> None:
    for entry in folder.iterdir():
        if not _own(entry):
            continue
        try:
            if entry.is_dir():
                _clear(entry)
                with contextlib.suppress(OSError):
                    entry.rmdir()  # kept if something else is in it
            else:
                entry.unlink()
        except OSError as exc:
            raise CbdslIOError(f"cannot clear {entry}: {exc.strerror or exc}") from None


def claim_out_dir(out: str | Path, *, force: bool = False, flag: str = "--out") -> Path:
    """Make ``out`` the run's folder: new or empty, or (``force``) cleared of cbdsl's files."""
    if str(out) == "":
        raise UsageError(f"{flag} needs a folder name (got an empty one)")
    folder = Path(out)
    if folder.is_dir():
        try:
            entries = sorted(p.name for p in folder.iterdir())
        except OSError as exc:
            raise CbdslIOError(f"{flag}: cannot read {folder}: {exc.strerror or exc}") from None
        if entries and not force:
            shown = ", ".join(entries[:5]) + (", …" if len(entries) > 5 else "")
            raise CbdslIOError(
                f"{flag}: {folder} is not empty ({shown}); a run owns its folder",
                hint="choose a new folder, or add --force to replace cbdsl's files in it",
            )
        if entries:
            _clear(folder)
    _writable(folder, flag)
    return folder


def _file_named(given: str | Path, flag: str, in_folder: str) -> Path:
    """``given`` as a file's path, or ``given/in_folder`` where ``given`` is a folder."""
    if str(given) == "":
        raise UsageError(f"{flag} needs a file name (got an empty one)")
    path = Path(given)
    return path / in_folder if path.is_dir() else path


def plot_destination(plot: str | Path, *, flag: str = "--plot") -> Path:
    """The figure's file: ``plot`` itself, or ``plot/plot.png`` for an existing folder."""
    path = _file_named(plot, flag, "plot.png")
    if path == Path(plot) and str(plot).endswith(("/", os.sep)):
        raise CbdslIOError(f"{flag}: no such folder: {plot}")
    if path.suffix.lower() not in PLOT_SUFFIXES:
        raise UsageError(
            f"{flag}: cannot tell the figure's format from {path.name!r}",
            choices=PLOT_SUFFIXES,
            hint="end the file name in .png, .pdf or .svg, or give an existing folder",
        )
    if path.is_dir():
        raise CbdslIOError(f"{flag}: {path} is a folder")
    _writable(path.parent, flag)
    return path


def report_destination(report: str | Path, *, flag: str = "--report") -> Path:
    """The HTML report's file: ``report`` itself, or ``report/report.html`` for a folder."""
    path = _file_named(report, flag, "report.html")
    _writable(path.parent, flag)
    return path
