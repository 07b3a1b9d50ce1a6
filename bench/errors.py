"""Exceptions and warnings of the bench (co-simulation, scenarios, CLI).

:class:`BenchError` and its subclasses are user mistakes or environment
problems that the CLI reports on one line with exit status 2, and so is
:class:`fmus.FmuBuildError` (re-exported here).
"""

from __future__ import annotations

# One build error for the whole project: the FMU builder's own (fmus cannot import bench).  The
# CLI reports it like a BenchError, on one line with status 2.
from fmus import FmuBuildError

__all__ = [
    "BenchError",
    "ScenarioError",
    "FmiStatusError",
    "FmuBuildError",
    "OutputError",
    "ModelCommandError",
    "MonitorCommandError",
    "BenchWarning",
]


class BenchError(Exception):
    """Base class of the bench's user-facing errors."""


class ScenarioError(BenchError, ValueError):
    """An invalid scenario file: names the file, the line and the field."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 field: str | None = None) -> None:
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f":{line}"
            where += ": "
        if field is not None:
            where += f"field '{field}': "
        super().__init__(where + message)
        self.path = path
        self.line = line
        self.field = field


class FmiStatusError(BenchError, RuntimeError):
    """An FMI call returned a status other than fmi2OK / fmi2Warning."""

    def __init__(self, function: str, status: int, time: float, instance: str = "",
                 detail: str = "") -> None:
        names = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error",
                 4: "fmi2Fatal", 5: "fmi2Pending"}
        who = f"{instance}: " if instance else ""
        why = f" ({detail})" if detail else ""
        super().__init__(f"{who}{function} returned {names.get(status, status)} at t = "
                         f"{time:.6g} s{why}")
        self.function = function
        self.status = status
        self.time = time
        self.instance = instance
        self.detail = detail

    def __reduce__(self) -> tuple:
        # the constructor's arguments, not the message: the error comes back whole from a
        # worker process (a pool or dask), whatever pickling helpers are loaded
        return (type(self), (self.function, self.status, self.time, self.instance, self.detail))


class OutputError(BenchError, OSError):
    """An output path that cannot be written."""


class ModelCommandError(BenchError, ValueError):
    """A user mistake in ``identify`` / ``predict`` (bad option, data the model cannot use)."""


class MonitorCommandError(BenchError, ValueError):
    """A user mistake in ``monitor`` / ``theory`` (bad fault spec, data the model cannot use)."""


class BenchWarning(UserWarning):
    """Base class of the bench's warnings."""
