"""The scheduler: fixed-rate ticks of a bound policy against a simulator backend."""

from cbdsl.scheduler.scheduler import Scheduler, SchedulerSettings, StepMonitor

__all__ = ["Scheduler", "SchedulerSettings", "StepMonitor"]
