"""Run logs and what is made of them: CSV/JSON files and plots."""

from cbdsl.report.log import Event, MemberRecord, RunLog, TickRecord
from cbdsl.report.writers import summary, write_events, write_run, write_summary, write_trajectory

__all__ = [
    "Event",
    "MemberRecord",
    "RunLog",
    "TickRecord",
    "summary",
    "write_events",
    "write_run",
    "write_summary",
    "write_trajectory",
]
