"""One exception root for everything the package raises on purpose."""

from .model.errors import InputError


class SocpError(Exception):
    """Root of the package's own errors (besides :class:`InputError` for bad data)."""


class InfeasibleError(SocpError):
    """No profile of this vehicle satisfies the route; the message says where and why."""


class ScheduleError(InfeasibleError):
    """An interval's time budget is below the minimum time the vehicle can achieve there."""

    def __init__(self, message: str, intervals: list[dict]):
        super().__init__(message)
        # [{interval, from_m, to_m, budget_s, min_time_s}], or for an arrive-by time
        # [{stop, interval (the one ending there), position_m, arrive_by_s, earliest_s}]
        self.intervals = intervals


class SolverError(SocpError):
    """Clarabel did not solve a problem; ``status`` carries its status string."""

    def __init__(self, message: str, status: str):
        super().__init__(message)
        self.status = status


class WorkerLost(SocpError):
    """A worker process of a parallel run died (the command line says how to run in-process)."""


__all__ = ["InfeasibleError", "InputError", "ScheduleError", "SocpError", "SolverError", "WorkerLost"]
