"""One exception root for everything the package raises on purpose: :class:`SocpError`.

The root and the errors of the lower layers are defined in ``model/errors.py`` (every layer
may raise them); the solve-level ones here."""

from .model.errors import InputError, InternalError, PatternError, SocpError


class InfeasibleError(SocpError):
    """No profile of this vehicle satisfies the route; the message says where and why."""


class ScheduleError(InfeasibleError):
    """An interval's time budget is below the minimum time the vehicle can achieve there."""

    def __init__(self, message: str, intervals: list[dict]):
        super().__init__(message)
        # [{interval, from_m, to_m, budget_s, min_time_s}], or for an arrive-by time
        # [{stop, interval (the one ending there), position_m, arrive_by_s, earliest_s}]
        self.intervals = intervals


class ReleasedError(SocpError, RuntimeError):
    """A solver used after ``release()`` freed it: build a new one."""


class SolverError(SocpError):
    """Clarabel did not solve a problem; ``status`` carries its status string."""

    def __init__(self, message: str, status: str):
        super().__init__(message)
        self.status = status


class WorkerLost(SocpError):
    """A worker process of a parallel run died (the command line says how to run in-process)."""


__all__ = ["InfeasibleError", "InputError", "InternalError", "PatternError", "ReleasedError", "ScheduleError",
           "SocpError", "SolverError", "WorkerLost"]
