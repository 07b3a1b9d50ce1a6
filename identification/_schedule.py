"""Scheduled delay blocks: an input's delay as a function of scheduling channels (§II).

The paper removes a constant delay from each input before CVA (§II: "inputs advanced to remove
delays").  On an engine the fuel-to-sensor transport delay is not constant: the exhaust gas of one
cycle reaches the UEGO after ``t_d = k_cyc 120 / N + rho V / mdot_exh`` seconds (fmus/MODEL.md
§1.7), 5 to 34 samples over the default run.  A
production ECU carries exactly this as a transport-delay table over rpm and load.  A scheduled
delay block writes the table as a linear form in user-given features of the input channels::

    v(s)    = clip(c_1 f_1(u(s)) + ... + c_k f_k(u(s)), 0, v_max)        [samples]
    w_j(t)  = z_j(s - v(s)),  s = t - b_j                                (linear interpolation)

for every term ``j`` that reads one of the scheduled inputs, on top of its fixed delay block
``b_j`` (the one the sequential tests give, :mod:`identification._delays`, run on the channels
once ``v`` is removed: the identification advances by ``v`` first, then by ``b_j``, and the model
reads the same way).  ``f_k`` are expressions over the channels (``"120/rpm"``, ``"1/maf"``; the
grammar of :mod:`identification._expression`), evaluated at the time ``s`` of the reading, as the
engine's delay line reads its buffer at the current delay; a fractional delay is read between the
two neighbouring samples with weights ``1 - f, f`` (as the engine's ``ring_read``).  The operator is
linear in ``z``, so the derivative of ``w`` along a fault parameter that acts on the term values
(an input gain on ``fpw``) is the same operator applied to the derivative of ``z``; a fault on a
channel a feature reads would move the delay itself and is refused by the monitor.

:func:`~identification._schedule_fit.estimate_schedule` estimates the coefficients by maximum
likelihood.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._basis import Basis
from ._errors import DataError, IdentificationError
from ._expression import ExpressionTerm, parse_expression

__all__ = ["DelaySchedule", "delay_form", "fractional_delay", "scheduled_terms"]


@dataclass(frozen=True, slots=True, kw_only=True)
class DelaySchedule:
    """The variable part of the delay of some inputs; immutable.

    Attributes
    ----------
    inputs : tuple of str
        The scheduled raw input channels; every basis term that reads one of them is delayed
        by ``v(t)`` on top of its fixed block.
    features : tuple of ExpressionTerm
        ``f_1 .. f_k`` over the input channels.
    coefficients : tuple of float
        ``c_1 .. c_k`` (samples per unit of the feature).
    max_delay : float
        ``v_max``, the clip of ``v(t)`` (samples, > 0); a model reads at most
        ``floor(v_max) + 1`` samples further back than its fixed blocks.
    """

    inputs: tuple[str, ...]
    features: tuple[ExpressionTerm, ...]
    coefficients: tuple[float, ...]
    max_delay: float

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "inputs", tuple(str(s) for s in self.inputs))
        set_(self, "coefficients", tuple(float(c) for c in self.coefficients))
        if not self.inputs:
            raise IdentificationError("delay schedule: 'inputs' must name at least one input")
        if len(set(self.inputs)) != len(self.inputs):
            raise IdentificationError(f"delay schedule: 'inputs' repeats a channel: "
                                      f"{list(self.inputs)}")
        if not self.features:
            raise IdentificationError("delay schedule: 'features' must give at least one "
                                      "expression")
        if len(self.coefficients) != len(self.features):
            raise IdentificationError(
                f"delay schedule: {len(self.features)} feature(s) but "
                f"{len(self.coefficients)} coefficient(s)")
        if not all(math.isfinite(c) for c in self.coefficients):
            raise IdentificationError("delay schedule: coefficients must be finite")
        if not (math.isfinite(self.max_delay) and self.max_delay > 0):
            raise IdentificationError(
                f"delay schedule: max_delay must be a positive number; got {self.max_delay!r}")
        set_(self, "max_delay", float(self.max_delay))

    # ------------------------------------------------------------ reading
    @property
    def channels(self) -> tuple[str, ...]:
        """The channels the features read (a fault on one of them would move the delay)."""
        seen: list[str] = []
        for f in self.features:
            seen += [c for c in f.channels if c not in seen]
        return tuple(seen)

    @property
    def reach(self) -> int:
        """Samples past the fixed block a delayed read may need: ``floor(v_max) + 1``."""
        return int(math.floor(self.max_delay)) + 1

    def feature_values(self, u: np.ndarray, channels: Sequence[str]) -> np.ndarray:
        """``f_k(u(t))``, ``(n_samples, k)``; a feature that is not finite is a :class:`DataError`
        naming it and the first sample."""
        col = {c: i for i, c in enumerate(channels)}
        missing = [c for c in self.channels if c not in col]
        if missing:
            raise DataError(f"delay schedule: feature channel(s) {missing} are not among the "
                            f"input channels {list(channels)}")
        out = np.empty((u.shape[0], len(self.features)))
        for k, f in enumerate(self.features):
            out[:, k] = f.values(u[:, [col[c] for c in f.channels]])
            bad = np.flatnonzero(~np.isfinite(out[:, k]))
            if bad.size:
                raise DataError(f"delay schedule: feature '{f.name}' is not finite at sample "
                                f"{int(bad[0])}")
        return out

    def variable_delay(self, u: np.ndarray, channels: Sequence[str]) -> np.ndarray:
        """``v(t) = clip(sum_k c_k f_k(u(t)), 0, v_max)``, ``(n_samples,)`` samples."""
        return delay_form(self.feature_values(u, channels), self.coefficients, self.max_delay)

    # --------------------------------------------------------- serialising
    def to_dict(self) -> dict[str, Any]:
        return {"inputs": list(self.inputs), "features": [f.name for f in self.features],
                "coefficients": list(self.coefficients), "max_delay": self.max_delay}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], channels: Sequence[str]) -> DelaySchedule:
        """Inverse of :meth:`to_dict`; ``channels`` are the basis's input channels."""
        for key in ("inputs", "features", "coefficients", "max_delay"):
            if key not in data:
                raise IdentificationError(f"delay_schedule: missing field '{key}'")
        ch = tuple(channels)
        unknown = [c for c in data["inputs"] if c not in ch]
        if unknown:
            raise IdentificationError(f"delay_schedule: inputs {unknown} are not among the "
                                      f"input channels {list(ch)}")
        return cls(inputs=tuple(data["inputs"]),
                   features=tuple(parse_expression(str(f), ch, what="feature")
                                  for f in data["features"]),
                   coefficients=tuple(float(c) for c in data["coefficients"]),
                   max_delay=float(data["max_delay"]))


def delay_form(features: np.ndarray, coefficients: Sequence[float], max_delay: float
               ) -> np.ndarray:
    """``clip(sum_k c_k f_k, 0, max_delay)`` for features ``(n_samples, k)``, summed feature by
    feature (elementwise, not a BLAS product) so that one row and a block of rows give the same
    bits: the streaming monitor evaluates one sample, the batch a record."""
    v = np.zeros(features.shape[0])
    for k, c in enumerate(coefficients):
        v += float(c) * features[:, k]
    return np.clip(v, 0.0, max_delay)


def scheduled_terms(basis: Basis, schedule: DelaySchedule | None) -> tuple[int, ...]:
    """Indices of the terms of ``basis`` that read a scheduled input."""
    if schedule is None:
        return ()
    s = set(schedule.inputs)
    return tuple(j for j, t in enumerate(basis.terms) if s.intersection(t.channels))


def fractional_delay(z: np.ndarray, block: int, v: np.ndarray) -> np.ndarray:
    """``z(s - v(s))`` at ``s = t - block``, read between samples (zero before the start).

    Parameters
    ----------
    z : (n_samples, ...) ndarray
        A term (or its derivatives along the trailing axes).
    block : int
        The fixed delay (samples, >= 0).
    v : (n_samples,) ndarray
        The variable delay, >= 0.

    Returns
    -------
    (n_samples, ...) ndarray
        ``(1 - f) z(s - i) + f z(s - i - 1)`` with ``i = floor(v(s))``, ``f = v(s) - i``,
        ``s = t - block``; a sample before the start reads as zero.
    """
    n = z.shape[0]
    block = int(block)
    out = np.zeros_like(z, dtype=float)
    if block >= n:
        return out
    i = np.floor(v)
    f = v - i
    pos = np.arange(n) - i.astype(np.int64)
    shape = (n,) + (1,) * (z.ndim - 1)
    ok0 = pos >= 0
    ok1 = pos >= 1
    w0 = np.where(ok0, 1.0 - f, 0.0).reshape(shape)
    w1 = np.where(ok1, f, 0.0).reshape(shape)
    read = w0 * z[np.where(ok0, pos, 0)] + w1 * z[np.where(ok1, pos - 1, 0)]
    out[block:] = read[:n - block]
    return out
