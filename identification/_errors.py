"""Exceptions and warnings of the identification package.

Every exception subclasses a builtin so that callers can catch ``ValueError``
or ``TypeError`` as usual; the CLI catches :class:`IdentificationError` and
prints its message on one line.
"""

from __future__ import annotations

__all__ = [
    "IdentificationError",
    "DataError",
    "ModelFileError",
    "IdentificationWarning",
    "IdentifiabilityWarning",
]


class IdentificationError(ValueError):
    """A user-facing error of the identification package (bad data, bad option)."""


class DataError(IdentificationError):
    """Data that cannot be used: NaN/inf, wrong shape, constant channel, too short."""


class ModelFileError(IdentificationError):
    """A model JSON file that cannot be read: missing field, wrong version, bad shape."""


class IdentificationWarning(UserWarning):
    """Base class of the warnings this package issues."""


class IdentifiabilityWarning(IdentificationWarning):
    """The data do not determine some parameters (collinear inputs, rank deficiency)."""
