"""Fault parameterisations as data transformations (Table II of the paper).

A fault parameter ``theta_a`` describes how the FAULTY data relate to the
nominal ones, exactly as in the paper: the monitor maps the recorded data
through ``x_model = f_a(x_recorded, theta_a)`` and scores the model's
one-step predictor on the mapped data.  At the null value ``theta0`` the map
is the identity, so the score is evaluated at the baseline model (§IV).

================  ===========================  ==========  ===========  ============
kind              recorded -> model            d/dtheta    d2/dtheta2   null value
================  ===========================  ==========  ===========  ============
``output_bias``   ``y_c - b``                  ``-1``      ``0``        ``0``
``input_bias``    ``u_c - c``                  ``-1``      ``0``        ``0``
``input_gain``    ``gamma * u_c``              ``u_c``     ``0``        ``1``
``transform``     ``func(x, theta)``           user        user         user
================  ===========================  ==========  ===========  ============

Signs.  *Output bias*: the data satisfy ``y = y_hat + b + nu`` (eq. 13), so
recorded afr that reads 0.2 high is ``b = +0.2`` and the one-step estimate
``theta0 + I^-1 U`` is about ``+0.2``.  Table II writes the bias function as
``afr + b`` with derivative ``+1``: that is the model of the data, ours is its
inverse applied to the data; the score ``U`` has the opposite sign, ``W_U``
(quadratic in ``U``) is the same.  *Input bias*: likewise the recorded input
reads ``c`` high.  *Input gain* (eqs. 15-17): the engine behaves as if its
input were ``gamma * u_c`` — an injector clogged to ``gamma = 0.7`` delivers
70 % of the commanded pulse width.  The paper simulates a clog by dividing
recorded ``fpw`` by ``gamma``: then ``gamma * (fpw / gamma) = fpw`` is what
the (nominal) data were generated with, so data ``fpw / 0.7`` correspond to
the true parameter ``gamma* = 0.7``, ``dtheta = gamma* - 1 = -0.3``, and the
one-step estimate ``1 + I^-1 U`` is below one.  The chain rule through every
basis term that uses the channel (``(gamma fpw)^2 -> 2 gamma fpw^2``, second
derivative ``2 fpw^2``) is carried by :meth:`identification.Basis.derivatives`.

At most one fault acts on a channel (composition order would otherwise be
ambiguous).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ._errors import MonitoringError

__all__ = ["Fault", "output_bias", "input_bias", "input_gain", "transform", "parse_fault"]

_KINDS = ("output_bias", "input_bias", "input_gain", "transform")


@dataclass(frozen=True, slots=True, kw_only=True)
class Fault:
    """A fault parameter acting on one data channel.

    Attributes
    ----------
    name : str
        Label of the parameter (column names ``W_U[name]``).
    kind : str
        One of ``output_bias``, ``input_bias``, ``input_gain``, ``transform``.
    channel : str
        The output or raw input channel it acts on.
    null_value : float
        ``theta0``, the no-fault value (0 for biases, 1 for gains).
    on_output : bool or None
        Whether ``channel`` is an output; ``None`` for a ``transform`` means
        "whichever the model has".
    func, dfunc, d2func : callable or None
        For ``transform``: ``func(x, theta) -> x_model``, its first and
        second derivatives with respect to ``theta``, each mapping an
        ``(n_samples,)`` array and a float to ``(n_samples,)``.
    """

    name: str
    kind: str
    channel: str
    null_value: float
    on_output: bool | None = None
    func: Callable[[np.ndarray, float], np.ndarray] | None = field(default=None, compare=False)
    dfunc: Callable[[np.ndarray, float], np.ndarray] | None = field(default=None, compare=False)
    d2func: Callable[[np.ndarray, float], np.ndarray] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise MonitoringError(f"fault kind must be one of {list(_KINDS)}; got {self.kind!r}")
        if not self.name or not isinstance(self.name, str):
            raise MonitoringError(f"fault name must be a non-empty string; got {self.name!r}")
        if self.kind == "transform" and not (callable(self.func) and callable(self.dfunc)
                                             and callable(self.d2func)):
            raise MonitoringError(
                f"fault '{self.name}': a transform needs callables func, dfunc and d2func")

    def apply(self, x: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Map recorded values to model values, with both theta-derivatives.

        Parameters
        ----------
        x : (n_samples,) ndarray
            The recorded channel.
        theta : float

        Returns
        -------
        value, first, second : (n_samples,) ndarrays
        """
        n = x.shape[0]
        if self.kind in ("output_bias", "input_bias"):
            return x - theta, np.full(n, -1.0), np.zeros(n)
        if self.kind == "input_gain":
            return theta * x, x.copy(), np.zeros(n)
        assert self.func is not None and self.dfunc is not None and self.d2func is not None
        out = []
        for label, f in (("func", self.func), ("dfunc", self.dfunc), ("d2func", self.d2func)):
            v = np.broadcast_to(np.asarray(f(x, float(theta)), dtype=float), (n,)).copy()
            if not np.all(np.isfinite(v)):
                raise MonitoringError(
                    f"fault '{self.name}': {label} returned NaN or inf on channel '{self.channel}'")
            out.append(v)
        return out[0], out[1], out[2]

    @property
    def description(self) -> str:
        return f"{self.name}:{self.kind}:{self.channel}"


# The built-in kinds: default label, null value theta0, whether the channel is an output.
_BUILTIN = {"output_bias": ("bias", 0.0, True), "input_bias": ("bias", 0.0, False),
            "input_gain": ("gain", 1.0, False)}


def _builtin(kind: str, channel: str, name: str | None) -> Fault:
    label, null, on_output = _BUILTIN[kind]
    return Fault(name=name or f"{label}[{channel}]", kind=kind, channel=channel,
                 null_value=null, on_output=on_output)


def _with_parameters(kind: str, what: str):
    """Append the Parameters / Returns sections the built-in makers share to a docstring."""
    label = _BUILTIN[kind][0]

    def deco(f):
        if f.__doc__ is None:  # python -OO
            return f
        f.__doc__ += f"""
    Parameters
    ----------
    channel : str
        The {what} channel.
    name : str, optional
        Label of the parameter (default ``{label}[channel]``).

    Returns
    -------
    Fault
    """
        return f
    return deco


@_with_parameters("output_bias", "output")
def output_bias(channel: str, *, name: str | None = None) -> Fault:
    """Additive bias ``b`` on an output: recorded ``y_c = y_c,nominal + b``; theta0 = 0.
    """
    return _builtin("output_bias", channel, name)


@_with_parameters("input_bias", "raw input")
def input_bias(channel: str, *, name: str | None = None) -> Fault:
    """Additive bias ``c`` on a raw input: recorded ``u_c = u_c,nominal + c``; theta0 = 0.
    """
    return _builtin("input_bias", channel, name)


@_with_parameters("input_gain", "raw input")
def input_gain(channel: str, *, name: str | None = None) -> Fault:
    """Gain ``gamma`` on a raw input: the engine sees ``gamma * u_c``; theta0 = 1 (eqs. 15-17).

    Recorded data ``u_c / gamma*`` (the paper's simulated clog, fpw / 0.7)
    have the true parameter ``gamma*``: the score points below one, the
    one-step estimate ``1 + I^-1 U`` is near ``gamma*`` and, to first order,
    ``W_U`` grows with slope ``(gamma* - 1)^2 I_s``.  Through a term like
    ``(gamma fpw)^2`` the log-likelihood is not quadratic in ``gamma``, so
    the measured slope departs from that first-order value (§VII: 0.25
    measured against 0.117).
    """
    return _builtin("input_gain", channel, name)


def transform(channel: str, func: Callable[[np.ndarray, float], np.ndarray],
              dfunc: Callable[[np.ndarray, float], np.ndarray],
              d2func: Callable[[np.ndarray, float], np.ndarray], *, null_value: float,
              name: str | None = None) -> Fault:
    """A user-supplied map ``x_model = func(x_recorded, theta)`` with its derivatives.

    ``func(x, null_value)`` must return ``x`` (the identity at the null);
    this is checked on the data when the fault is used.

    Parameters
    ----------
    channel : str
        An output or raw input channel of the model.
    func, dfunc, d2func : callable
        ``(x, theta) -> (n_samples,)``: the map and its first and second
        theta-derivatives.
    null_value : float
        ``theta0``.
    name : str, optional
        Label of the parameter (default ``transform[channel]``).

    Returns
    -------
    Fault
    """
    return Fault(name=name or f"transform[{channel}]", kind="transform", channel=channel,
                 null_value=float(null_value), func=func, dfunc=dfunc, d2func=d2func)


def parse_fault(spec: str) -> Fault:
    """Parse ``NAME:KIND:CHANNEL`` (the CLI's ``--fault``), e.g. ``clog:input_gain:fpw``.

    Parameters
    ----------
    spec : str
        ``NAME:KIND:CHANNEL`` with KIND ``output_bias``, ``input_bias`` or ``input_gain``.

    Returns
    -------
    Fault
    """
    parts = spec.split(":")
    if len(parts) != 3 or not all(parts):
        raise MonitoringError(
            f"--fault must be NAME:KIND:CHANNEL (e.g. clog:input_gain:fpw); got {spec!r}")
    name, kind, channel = parts
    if kind not in _BUILTIN:
        raise MonitoringError(
            f"--fault {spec!r}: kind must be one of {sorted(_BUILTIN)}; got {kind!r}")
    return _builtin(kind, channel, name)


def check_faults(faults: Sequence[Fault], outputs: Sequence[str],
                 inputs: Sequence[str], *, schedule_channels: Sequence[str] = ()
                 ) -> tuple[Fault, ...]:
    """Validate faults against a model's channels; return them as a tuple.

    ``schedule_channels`` are the channels the model's delay schedule reads: a fault there
    would move the delay itself, whose derivative the score does not carry, so it is refused.
    """
    faults = tuple(faults)
    if not faults:
        raise MonitoringError("at least one fault is needed")
    for f in faults:
        if not isinstance(f, Fault):
            raise MonitoringError(f"faults must be Fault objects; got {type(f).__name__}")
    names = [f.name for f in faults]
    if len(set(names)) != len(names):
        raise MonitoringError(f"fault names must be distinct; got {names}")
    seen: dict[str, str] = {}
    for f in faults:
        if f.on_output is True and f.channel not in outputs:
            raise MonitoringError(
                f"fault '{f.name}' ({f.kind}) acts on output '{f.channel}', which the model "
                f"lacks; outputs are {list(outputs)}")
        if f.on_output is False and f.channel not in inputs:
            raise MonitoringError(
                f"fault '{f.name}' ({f.kind}) acts on input '{f.channel}', which the model "
                f"lacks; input channels are {list(inputs)}")
        if f.on_output is None and f.channel not in outputs and f.channel not in inputs:
            raise MonitoringError(
                f"fault '{f.name}' acts on channel '{f.channel}', which the model lacks; "
                f"outputs are {list(outputs)}, inputs {list(inputs)}")
        if f.channel in seen:
            raise MonitoringError(
                f"faults '{seen[f.channel]}' and '{f.name}' both act on channel "
                f"'{f.channel}'; at most one fault per channel")
        seen[f.channel] = f.name
        if f.on_output is not True and f.channel in schedule_channels and (
                f.on_output is False or f.channel not in outputs):
            raise MonitoringError(
                f"fault '{f.name}' acts on input '{f.channel}', which the model's delay "
                f"schedule reads (its features {list(schedule_channels)} set the delay): the "
                "score would miss the fault's effect on the delay; monitor a model whose "
                "schedule does not read it")
    return faults


def check_model_faults(faults: Sequence[Fault], model) -> tuple[Fault, ...]:
    """:func:`check_faults` against an :class:`~identification.InnovationsModel`: its outputs, its
    input channels and the channels its delay schedule reads (if it has one)."""
    schedule = getattr(model, "delay_schedule", None)
    return check_faults(faults, model.output_names, model.input_channels,
                        schedule_channels=() if schedule is None else schedule.channels)
