"""Excitation profiles: the bench's input trajectories, vectorised (fmus/MODEL.md §4).

A profile turns a frozen spec into an ``(n_samples, 5)`` array of the inputs in
:data:`INPUT_NAMES`: throttle ``TPS`` [%], dyno ``rpm_setpoint`` [rpm], ``VIgnition`` [V], the spark
excitation ``SA_offset`` [deg] (added by the ECU to its base map) and the ``fuel_multiplier`` [-]
(applied by the ECU after its trims, so the lambda loop sees it as a disturbance).  Sample ``k`` is
the value applied during ``[k h, (k + 1) h)``.

Profiles
--------
identification
    Warm idle; shuffled operating-point blocks over an rpm x MAP grid, each a settle then
    simultaneous independent multi-level APRBS on TPS, SA, fuel, VIgnition and dyno speed; idle with
    sharp tip-ins (wall-wetting excitation).  Multi-level (not binary) so that u and u**2 are not
    affinely dependent within a block (§4).
constant
    One operating point.
steps
    Timed set-points, each holding until the next.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base_tps import base_tps
from .schema import FieldCheckError
from .seeds import Seeds

__all__ = ["INPUT_NAMES", "Excitation", "IdentificationProfile", "ConstantProfile",
           "OperatingPoint", "StepPoint", "StepsProfile", "Profile", "aprbs", "make_excitation",
           "NOMINAL_VIGNITION"]

INPUT_NAMES: tuple[str, ...] = ("TPS", "rpm_setpoint", "VIgnition", "SA_offset", "fuel_multiplier")
NOMINAL_VIGNITION = 13.6


@dataclass(frozen=True, slots=True, kw_only=True)
class Excitation:
    """Input trajectories of one run.

    Attributes
    ----------
    names : tuple of str
        :data:`INPUT_NAMES`.
    values : (n_samples, 5) ndarray of float64
        Read-only.
    """

    names: tuple[str, ...]
    values: np.ndarray

    def column(self, name: str) -> np.ndarray:
        """The ``(n_samples,)`` trajectory of input ``name``."""
        return self.values[:, self.names.index(name)]


def _check_hold(name: str, hold: tuple[float, float]) -> None:
    if not 0 < hold[0] <= hold[1]:
        raise FieldCheckError(name, f"needs 0 < min <= max; got [{hold[0]}, {hold[1]}]")


@dataclass(frozen=True, slots=True, kw_only=True)
class IdentificationProfile:
    """Settings of the identification profile (§4); see the README table for each field."""

    idle_time: float = 60.0
    idle_rpm: float = 650.0
    idle_map: float = 38.0
    rpm_grid: tuple[float, ...] = (700.0, 1200.0, 1800.0, 2500.0, 3200.0)
    map_grid: tuple[float, ...] = (35.0, 55.0, 80.0)
    block_time: float = 70.0
    settle_time: float = 10.0
    ramp_time: float = 2.0
    levels: int = 6
    tps_amplitude: float = 3.5
    tps_hold: tuple[float, float] = (0.2, 2.0)
    sa_amplitude: float = 4.0
    sa_hold: tuple[float, float] = (0.5, 3.0)
    fuel_amplitude: float = 0.04
    fuel_hold: tuple[float, float] = (0.3, 2.0)
    vignition_levels: tuple[float, ...] = (12.8, 13.6, 14.4)
    vignition_hold: tuple[float, float] = (10.0, 30.0)
    rpm_amplitude: float = 50.0
    rpm_hold: tuple[float, float] = (2.0, 10.0)
    tipins: int = 5
    tipin_tps: float = 30.0
    tipin_hold: float = 1.5
    tipin_rise: float = 0.05

    kind = "identification"

    def __post_init__(self) -> None:
        if self.settle_time >= self.block_time:
            raise FieldCheckError("settle_time", f"must be < block_time = {self.block_time}; "
                                  f"got {self.settle_time}")
        if self.ramp_time > self.settle_time:
            raise FieldCheckError("ramp_time", f"must be <= settle_time = {self.settle_time}; "
                                  f"got {self.ramp_time}")
        for name in ("tps_hold", "sa_hold", "fuel_hold", "vignition_hold", "rpm_hold"):
            _check_hold(name, getattr(self, name))
        for r in self.rpm_grid + (self.idle_rpm,):
            for m in self.map_grid + (self.idle_map,):
                try:
                    base_tps(r, m)
                except ValueError as exc:
                    field = "idle_rpm" if r == self.idle_rpm else "rpm_grid"
                    raise FieldCheckError(field, str(exc)) from None

    @property
    def n_blocks(self) -> int:
        return len(self.rpm_grid) * len(self.map_grid)

    def minimum_time(self) -> float:
        """Shortest record [s] with room for the final idle and its tip-ins."""
        return (self.idle_time + self.n_blocks * self.block_time + self.ramp_time
                + self.tipins * (2 * self.tipin_rise + 2 * self.tipin_hold + 1.0))

    #: Natural length of the profile: the paper's data set.
    default_samples = 117_230


@dataclass(frozen=True, slots=True, kw_only=True)
class OperatingPoint:
    """One steady operating point (the inputs held constant)."""

    rpm: float
    TPS: float
    VIgnition: float = NOMINAL_VIGNITION
    SA_offset: float = 0.0
    fuel_multiplier: float = 1.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstantProfile:
    """Hold ``operating_point`` for the whole run."""

    operating_point: OperatingPoint

    kind = "constant"
    default_samples = None

    def minimum_time(self) -> float:
        return 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class StepPoint:
    """A set-point from ``time`` on; ``None`` keeps the previous value."""

    time: float
    rpm: float | None = None
    TPS: float | None = None
    VIgnition: float | None = None
    SA_offset: float | None = None
    fuel_multiplier: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class StepsProfile:
    """Piecewise-constant inputs; the first step is at time 0 and gives ``rpm`` and ``TPS``."""

    steps: tuple[StepPoint, ...]

    kind = "steps"
    default_samples = None

    def __post_init__(self) -> None:
        first = self.steps[0]
        if first.time != 0.0 or first.rpm is None or first.TPS is None:
            raise FieldCheckError("steps", "the first step needs time: 0, rpm and TPS; got "
                                  f"time {first.time}, rpm {first.rpm}, TPS {first.TPS}")
        times = [s.time for s in self.steps]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise FieldCheckError("steps", f"step times must increase strictly; got {times}")

    def minimum_time(self) -> float:
        return self.steps[-1].time


Profile = IdentificationProfile | ConstantProfile | StepsProfile


def aprbs(rng: np.random.Generator, n: int, levels: np.ndarray, hold: tuple[int, int]) -> np.ndarray:
    """Amplitude-modulated PRBS: random levels held for random times.

    Consecutive holds always take different levels, so a hold is never silently longer than
    ``hold[1]``.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
        Number of samples.
    levels : (n_levels,) ndarray
        The amplitude levels, ``n_levels >= 2``.
    hold : (int, int)
        Inclusive range of the hold time in samples, ``1 <= hold[0] <= hold[1]``.

    Returns
    -------
    (n,) ndarray of float64
    """
    levels = np.asarray(levels, dtype=float)
    n_levels = levels.size
    count = n // hold[0] + 2
    holds = rng.integers(hold[0], hold[1] + 1, size=count)
    jumps = rng.integers(1, n_levels, size=count)
    jumps[0] = rng.integers(0, n_levels)
    index = np.cumsum(jumps) % n_levels
    return np.repeat(levels[index], holds)[:n]


def _samples(seconds: float, h: float) -> int:
    return int(round(seconds / h))


def _ramp(start: float, stop: float, n: int, total: int) -> np.ndarray:
    """``n`` samples from ``start`` to ``stop`` then ``stop`` held to ``total`` samples."""
    out = np.full(total, stop, dtype=float)
    if n > 0:
        out[:n] = np.linspace(start, stop, n, endpoint=False)
    return out


def _identification(p: IdentificationProfile, n: int, h: float, seeds: Seeds) -> np.ndarray:
    g_tps, g_sa, g_fuel, g_vign, g_rpm, g_order = (
        seeds.generator(s) for s in ("TPS", "SA_offset", "fuel_multiplier", "VIgnition",
                                     "rpm_setpoint", "block_order"))
    u = np.empty((n, len(INPUT_NAMES)))
    u[:, 2] = NOMINAL_VIGNITION
    u[:, 3] = 0.0
    u[:, 4] = 1.0
    idle_tps = base_tps(p.idle_rpm, p.idle_map)
    n_idle, n_block = _samples(p.idle_time, h), _samples(p.block_time, h)
    n_settle, n_ramp = _samples(p.settle_time, h), _samples(p.ramp_time, h)
    n_exc = n_block - n_settle
    u[:n_idle, 0], u[:n_idle, 1] = idle_tps, p.idle_rpm

    points = [(r, m) for r in p.rpm_grid for m in p.map_grid]
    order = g_order.permutation(len(points))
    prev_tps, prev_rpm = idle_tps, p.idle_rpm
    sym = np.linspace(-1.0, 1.0, p.levels)

    def hold(rng_hold: tuple[float, float]) -> tuple[int, int]:
        return max(1, _samples(rng_hold[0], h)), max(1, _samples(rng_hold[1], h))

    for j, i in enumerate(order):
        rpm, map_kpa = points[i]
        tps = base_tps(rpm, map_kpa)
        a = n_idle + j * n_block
        block = slice(a, a + n_block)
        exc = slice(a + n_settle, a + n_block)
        u[block, 0] = _ramp(prev_tps, tps, n_ramp, n_block)
        u[block, 1] = _ramp(prev_rpm, rpm, n_ramp, n_block)
        # TPS levels span [base - A, base + A] cut to [0, 100] % and re-spread evenly, so a
        # low-load point keeps all its distinct levels instead of piling clipped ones at 0 %.
        lo, hi = max(0.0, tps - p.tps_amplitude), min(100.0, tps + p.tps_amplitude)
        u[exc, 0] = aprbs(g_tps, n_exc, np.linspace(lo, hi, p.levels), hold(p.tps_hold))
        u[exc, 3] = aprbs(g_sa, n_exc, p.sa_amplitude * sym, hold(p.sa_hold))
        u[exc, 4] = 1.0 + aprbs(g_fuel, n_exc, p.fuel_amplitude * sym, hold(p.fuel_hold))
        u[exc, 2] = aprbs(g_vign, n_exc, np.asarray(p.vignition_levels), hold(p.vignition_hold))
        u[exc, 1] += aprbs(g_rpm, n_exc, p.rpm_amplitude * sym, hold(p.rpm_hold))
        prev_tps, prev_rpm = tps, rpm

    a = n_idle + len(points) * n_block
    n_final = n - a
    u[a:, 0] = _ramp(prev_tps, idle_tps, n_ramp, n_final)
    u[a:, 1] = _ramp(prev_rpm, p.idle_rpm, n_ramp, n_final)
    # Tip-ins 0 -> tipin_tps -> 0 spread evenly over the final idle after the ramp down.
    n_rise, n_top = max(1, _samples(p.tipin_rise, h)), _samples(p.tipin_hold, h)
    spacing = (n_final - n_ramp) // max(p.tipins, 1)
    shape = np.concatenate([np.linspace(0.0, 1.0, n_rise, endpoint=False), np.ones(n_top),
                            np.linspace(1.0, 0.0, n_rise + 1)[1:]])
    for e in range(p.tipins):
        s = a + n_ramp + e * spacing + (spacing - shape.size) // 2
        seg = u[s:s + shape.size, 0]
        seg[:] = idle_tps + (p.tipin_tps - idle_tps) * shape
    np.clip(u[:, 0], 0.0, 100.0, out=u[:, 0])
    return u


def _constant(p: ConstantProfile, n: int) -> np.ndarray:
    op = p.operating_point
    row = np.array([op.TPS, op.rpm, op.VIgnition, op.SA_offset, op.fuel_multiplier])
    return np.tile(row, (n, 1))


def _steps(p: StepsProfile, n: int, h: float) -> np.ndarray:
    u = np.empty((n, len(INPUT_NAMES)))
    attrs = ("TPS", "rpm", "VIgnition", "SA_offset", "fuel_multiplier")
    defaults = (None, None, NOMINAL_VIGNITION, 0.0, 1.0)
    starts = np.array([_samples(s.time, h) for s in p.steps])
    for c, (attr, default) in enumerate(zip(attrs, defaults)):
        values, current = [], default
        for s in p.steps:
            v = getattr(s, attr)
            current = v if v is not None else current
            values.append(current)
        # index of the step in force at each sample: the last start <= k
        idx = np.searchsorted(starts, np.arange(n), side="right") - 1
        u[:, c] = np.asarray(values, dtype=float)[idx]
    return u


def make_excitation(profile: Profile, *, samples: int, sample_time: float,
                    seeds: Seeds) -> Excitation:
    """Build the input trajectories of ``profile``.

    Parameters
    ----------
    profile : IdentificationProfile, ConstantProfile or StepsProfile
    samples : int
        Number of samples ``n_samples``.
    sample_time : float
        Sample (communication) time ``h`` [s].
    seeds : Seeds
        From :func:`bench.seeds.derive_seeds`; each input uses its own stream.

    Returns
    -------
    Excitation
        ``values`` has shape ``(samples, 5)``.
    """
    if samples < 1:
        raise ValueError(f"samples must be >= 1; got {samples}")
    if isinstance(profile, IdentificationProfile):
        if samples * sample_time < profile.minimum_time() - 1e-9:
            raise ValueError(f"the identification profile needs >= {profile.minimum_time():.6g} s;"
                             f" got {samples * sample_time:.6g} s")
        u = _identification(profile, samples, sample_time, seeds)
    elif isinstance(profile, ConstantProfile):
        u = _constant(profile, samples)
    elif isinstance(profile, StepsProfile):
        u = _steps(profile, samples, sample_time)
    else:
        raise TypeError(f"profile must be one of {Profile}; got {type(profile).__name__}")
    u.setflags(write=False)
    return Excitation(names=INPUT_NAMES, values=u)
