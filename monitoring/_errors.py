"""Exceptions and warnings of the monitoring package."""

from __future__ import annotations

__all__ = ["MonitoringError", "MonitoringWarning", "SingularInformationWarning"]


class MonitoringError(ValueError):
    """A user-facing monitoring error (unknown channel, NaN data, singular information)."""


class MonitoringWarning(UserWarning):
    """Base class of the warnings this package issues."""


class SingularInformationWarning(MonitoringWarning):
    """The Fisher information is (nearly) singular: some fault is invisible in the data."""
