"""Fault schedules and their two injection methods.

Faults (fmus/MODEL.md §2.4, the paper §VI-VII):

``afr_sensor_bias``
    the UEGO reads ``afr_true + b`` (``size`` = b [AFR]).
``injector_clog``
    the injectors deliver ``gamma`` times the fuel of a clean injector (``gamma`` < 1).

Both follow one activity rule ``a(t)`` in [0, 1] (fmus/INTERFACE.md): 0 before ``onset``; linear
from 0 to 1 over ``ramp`` seconds; 1 until ``onset + ramp + duration`` when ``duration > 0``
(until the end when ``duration == 0``), 0 afterwards.  The active bias is ``b a(t)`` and the active
gain ``1 + (gamma - 1) a(t)``.

Injection methods:

``in_loop``
    the engine FMU's fault parameters are set, so the ECU's lambda loop reacts.
``recorded``
    the paper's method: simulate without the fault, then add ``b a(t)`` to the recorded ``afr`` and
    divide the recorded ``fpw`` by the active gain.  Only ``afr`` / ``fpw`` and the ground-truth
    columns ``afr_sensor_bias`` / ``injector_gain`` change.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

__all__ = ["AfrSensorBias", "InjectorClog", "ScheduledFault", "activity", "engine_fault_parameters",
           "apply_recorded", "INJECTION_MODES", "RecordedFaults", "recorded_faults",
           "MonitoredAs", "MONITORED_AS", "monitor_fault"]

INJECTION_MODES: tuple[str, ...] = ("in_loop", "recorded")


def activity(t: np.ndarray, onset: float, ramp: float, duration: float) -> np.ndarray:
    """The fault activity ``a(t)``.

    Parameters
    ----------
    t : (n_samples,) ndarray
        Times [s].
    onset, ramp, duration : float
        [s]; ``duration == 0`` means until the end.

    Returns
    -------
    (n_samples,) ndarray in [0, 1]
    """
    t = np.asarray(t, dtype=float)
    if ramp > 0:
        a = np.clip((t - onset) / ramp, 0.0, 1.0)
    else:
        a = (t >= onset).astype(float)
    if duration > 0:
        a = np.where(t >= onset + ramp + duration, 0.0, a)
    return a


@dataclass(frozen=True, slots=True, kw_only=True)
class _Scheduled:
    """The schedule every fault shares: ``onset``, ``ramp``, ``duration`` [s] of :func:`activity`.

    A subclass names its engine FMU parameters ``<_prefix>_onset``, ``_ramp``, ``_duration``
    (fmus/INTERFACE.md) and adds its size.
    """

    onset: float = 0.0
    ramp: float = 0.0
    duration: float = 0.0

    _prefix: ClassVar[str]

    def _schedule_parameters(self) -> dict[str, float]:
        p = self._prefix
        return {f"{p}_onset": self.onset, f"{p}_ramp": self.ramp, f"{p}_duration": self.duration}

    def _activity(self, t: np.ndarray) -> np.ndarray:
        return activity(t, self.onset, self.ramp, self.duration)


@dataclass(frozen=True, slots=True, kw_only=True)
class AfrSensorBias(_Scheduled):
    """Additive bias ``size`` [AFR] on the measured afr; ``onset``, ``ramp``, ``duration`` [s]."""

    size: float

    kind: ClassVar[str] = "afr_sensor_bias"
    column: ClassVar[str] = "afr_sensor_bias"
    _prefix: ClassVar[str] = "bias"

    def engine_parameters(self) -> dict[str, float]:
        """Engine FMU parameters that inject the fault in the loop."""
        return {"afr_sensor_bias": self.size, **self._schedule_parameters()}

    def active(self, t: np.ndarray) -> np.ndarray:
        """``(n_samples,)`` active bias ``b a(t)``."""
        return self.size * self._activity(t)


@dataclass(frozen=True, slots=True, kw_only=True)
class InjectorClog(_Scheduled):
    """Injector flow gain ``gamma`` (delivered / commanded fuel); ``onset``, ``ramp``,
    ``duration`` [s]."""

    gamma: float

    kind: ClassVar[str] = "injector_clog"
    column: ClassVar[str] = "injector_gain"
    _prefix: ClassVar[str] = "clog"

    def engine_parameters(self) -> dict[str, float]:
        """Engine FMU parameters that inject the fault in the loop."""
        return {"injector_gain": self.gamma, **self._schedule_parameters()}

    def active(self, t: np.ndarray) -> np.ndarray:
        """``(n_samples,)`` active gain ``1 + (gamma - 1) a(t)``."""
        return 1.0 + (self.gamma - 1.0) * self._activity(t)


ScheduledFault = AfrSensorBias | InjectorClog


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitoredAs:
    """How the monitor parameterises one of the bench's faults (monitoring, Table II).

    Attributes
    ----------
    kind : str
        The monitor's fault kind (:func:`monitoring.parse_fault`'s ``KIND``).
    channel : str
        The dataset channel the parameter acts on.
    size_field : str
        The bench fault's attribute that is the parameter's true value ``theta*``.
    null_value : float
        ``theta0``, the value without the fault.
    """

    kind: str
    channel: str
    size_field: str
    null_value: float


#: The bench's fault kinds as the monitor scores them.  ``afr_sensor_bias`` of size b reads
#: ``afr_true + b``: the monitor's ``output_bias`` on afr, theta* = b.  ``injector_clog`` gamma
#: delivers gamma times the commanded fuel: the monitor's ``input_gain`` on fpw (the engine sees
#: gamma fpw), theta* = gamma, both in the loop (the ECU commands fpw, the engine gets gamma fpw) and
#: recorded (recorded fpw / gamma, whose gamma multiple is the nominal fpw).
MONITORED_AS: dict[str, MonitoredAs] = {
    AfrSensorBias.kind: MonitoredAs(kind="output_bias", channel="afr", size_field="size",
                                    null_value=0.0),
    InjectorClog.kind: MonitoredAs(kind="input_gain", channel="fpw", size_field="gamma",
                                   null_value=1.0),
}


def monitor_fault(fault: ScheduledFault, *, name: str | None = None) -> tuple[Any, float]:
    """The monitor's parameter for a bench fault and its true value.

    Parameters
    ----------
    fault : AfrSensorBias or InjectorClog
    name : str, optional
        The parameter's label (default the monitor's own, e.g. ``output_bias[afr]``).

    Returns
    -------
    parameter : monitoring.Fault
    theta_star : float
        The parameter's value while the fault is fully active (``dtheta = theta_star - null``).
    """
    import monitoring

    how = MONITORED_AS[fault.kind]
    make = {"output_bias": monitoring.output_bias, "input_gain": monitoring.input_gain,
            "input_bias": monitoring.input_bias}[how.kind]
    return make(how.channel, name=name), float(getattr(fault, how.size_field))


def engine_fault_parameters(faults: tuple[ScheduledFault, ...]) -> dict[str, float]:
    """All engine fault parameters for in-loop injection (nominal values for absent faults)."""
    params = {**AfrSensorBias(size=0.0).engine_parameters(),
              **InjectorClog(gamma=1.0).engine_parameters()}
    for f in faults:
        params.update(f.engine_parameters())
    return params


def apply_recorded(faults: tuple[ScheduledFault, ...], channels: tuple[str, ...],
                   data: np.ndarray) -> np.ndarray:
    """Add the faults to a fault-free record, the paper's way.

    Parameters
    ----------
    faults : tuple of ScheduledFault
    channels : tuple of str
        Column names of ``data``; must include ``time``, ``afr``, ``fpw``, ``afr_sensor_bias`` and
        ``injector_gain``.
    data : (n_samples, n_channels) ndarray
        The fault-free record.

    Returns
    -------
    (n_samples, n_channels) ndarray
        A copy in which only ``afr`` (bias), ``fpw`` (clog) and the matching ground-truth columns
        differ from ``data``.
    """
    out = np.array(data, dtype=float, copy=True)
    t = out[:, channels.index("time")]
    for f in faults:
        value = f.active(t)
        out[:, channels.index(f.column)] = value
        if isinstance(f, AfrSensorBias):
            out[:, channels.index("afr")] += value
        else:
            out[:, channels.index("fpw")] /= value
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class RecordedFaults:
    """What a dataset says about the faults it holds.

    Attributes
    ----------
    known : bool
        The dataset records its fault schedule (its scenario, or the ground-truth columns).
    onset : float or None
        The earliest fault onset [s]; None when ``known`` and fault-free, or unknown.
    description : str
        The faults in words (for messages), e.g. ``injector_clog gamma 0.7 from 585 s``.
    """

    known: bool
    onset: float | None
    description: str

    @property
    def fault_free(self) -> bool:
        return self.known and self.onset is None


def recorded_faults(metadata: Mapping[str, Any], channels: tuple[str, ...],
                    column: Callable[[str], np.ndarray], *, schema: Any = None) -> RecordedFaults:
    """The fault schedule of a dataset: its scenario's ``faults``, else its ground-truth columns.

    Parameters
    ----------
    metadata : Mapping
        The dataset's metadata (``scenario_text`` of a simulated dataset).
    channels : tuple of str
    column : callable
        ``column(name) -> (n_samples,) ndarray`` (e.g. ``Dataset.column``).
    schema : Section, optional
        The scenario schema to parse ``scenario_text`` with (the CLI's, with every section).

    Returns
    -------
    RecordedFaults
        ``known=False`` for data from elsewhere (no scenario, no truth columns).
    """
    from .errors import BenchError
    from .scenario import SCENARIO_SCHEMA, parse_scenario

    text = metadata.get("scenario_text")
    if isinstance(text, str):
        try:
            scen = parse_scenario(text, "<dataset metadata>", schema=schema or SCENARIO_SCHEMA)
        except BenchError:
            scen = None
        if scen is not None:
            if not scen.faults:
                return RecordedFaults(known=True, onset=None, description="no fault")
            words = ", ".join(
                f"{f.kind} {'size' if isinstance(f, AfrSensorBias) else 'gamma'} "
                f"{f.size if isinstance(f, AfrSensorBias) else f.gamma:g} from {f.onset:g} s"
                for f in scen.faults)
            return RecordedFaults(known=True, onset=min(f.onset for f in scen.faults),
                                  description=words)
    # truth columns: nominal bias 0 and gain 1 (the sample at the onset may show the value one
    # internal step earlier, so this onset can be one sample late)
    nominal = {AfrSensorBias.column: 0.0, InjectorClog.column: 1.0}
    if "time" in channels and all(c in channels for c in nominal):
        t = column("time")
        starts = []
        for c, v in nominal.items():
            off = np.flatnonzero(column(c) != v)
            if off.size:
                starts.append((float(t[off[0]]), c))
        if not starts:
            return RecordedFaults(known=True, onset=None, description="no fault")
        return RecordedFaults(known=True, onset=min(s for s, _ in starts),
                              description=", ".join(f"{c} off nominal from {s:g} s"
                                                    for s, c in starts))
    return RecordedFaults(known=False, onset=None, description="unknown")
