"""Alarms of a statistic path: episodes, detection after a fault onset, thresholds from NoFault data.

The paper sets the detection threshold from the statistic on fault-free data (§VI-VII: "the
score test statistic at 10 samples after the fault exceeds twice the maximum value of 23 of the
test statistic due to mismodeling under the null hypothesis"), because with a mismodelled
baseline the chi-square level is crossed on NoFault data too.  This module holds

* :func:`alarm_episodes`: the maximal runs of ``statistic > threshold`` with start, end and
  peak (not only the first crossing);
* :func:`assess_onset`: the first alarm at or after a known fault onset (the detection delay,
  in samples and seconds) and the episodes that start before it (false alarms);
* :func:`calibrate`: thresholds at ``factor`` times the NoFault maximum of each statistic;
* :func:`block_calibration_test`: an exact test that the score statistic is calibrated on a
  stretch of data known to be fault-free.
"""

from __future__ import annotations

import math
import types
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.stats

from ._errors import MonitoringError
from ._stats import quad_inv

__all__ = ["AlarmEpisode", "OnsetAssessment", "Calibration", "BlockCalibrationTest",
           "alarm_episodes", "assess_onset", "calibrate", "block_calibration_test",
           "STATISTICS", "PAPER_FACTOR"]

#: The statistics a :class:`~monitoring.MonitorResult` may carry, in report order.
STATISTICS: tuple[str, ...] = ("cumulative", "window", "glr", "robust")
#: The paper's threshold rule (§VI): twice the NoFault maximum.
PAPER_FACTOR = 2.0


@dataclass(frozen=True, slots=True, kw_only=True)
class AlarmEpisode:
    """One maximal run of samples with ``statistic > threshold``.

    Attributes
    ----------
    statistic : str
    start_index, end_index : int
        First and last sample of the run (inclusive).
    start_time, end_time : float
    peak_index : int
        Where the statistic is largest in the run.
    peak_time, peak_value : float
    """

    statistic: str
    start_index: int
    end_index: int
    start_time: float
    end_time: float
    peak_index: int
    peak_time: float
    peak_value: float

    @property
    def n_samples(self) -> int:
        return self.end_index - self.start_index + 1

    def to_json_dict(self) -> dict:
        return {"start_index": self.start_index, "start_time": self.start_time,
                "end_index": self.end_index, "end_time": self.end_time,
                "peak_index": self.peak_index, "peak_time": self.peak_time,
                "peak_value": self.peak_value}

    def summary(self) -> str:
        return (f"{self.start_time:.6g}-{self.end_time:.6g} s (samples {self.start_index}-"
                f"{self.end_index}), peak {self.peak_value:.4g} at {self.peak_time:.6g} s")


def alarm_episodes(name: str, statistic: np.ndarray, threshold: float,
                   time: np.ndarray) -> tuple[AlarmEpisode, ...]:
    """The maximal runs of ``statistic > threshold`` (NaN counts as below).

    Parameters
    ----------
    name : str
        The statistic's name, carried into each episode.
    statistic : (n_samples,) ndarray
    threshold : float
    time : (n_samples,) ndarray

    Returns
    -------
    tuple of AlarmEpisode
        In time order; empty when the threshold is never exceeded.
    """
    stat = np.asarray(statistic, dtype=float)
    with np.errstate(invalid="ignore"):
        above = np.concatenate([[False], stat > threshold, [False]])
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    starts, stops = edges[::2], edges[1::2]  # stop is one past the end
    if starts.size == 0:
        return ()
    clean = np.where(np.isnan(stat), -np.inf, stat)
    out = []
    for a, b in zip(starts.tolist(), stops.tolist()):  # one step per episode, not per sample
        k = a + int(np.argmax(clean[a:b]))
        out.append(AlarmEpisode(statistic=name, start_index=a, end_index=b - 1,
                                start_time=float(time[a]), end_time=float(time[b - 1]),
                                peak_index=k, peak_time=float(time[k]),
                                peak_value=float(stat[k])))
    return tuple(out)


@dataclass(frozen=True, slots=True, kw_only=True)
class OnsetAssessment:
    """A statistic's alarms judged against a known fault onset.

    Attributes
    ----------
    statistic : str
    threshold : float
    onset_index : int or None
        First sample at or after the onset time; None: no fault in the record (every alarm is
        false) or the onset is unknown.
    onset_time : float or None
        The fault onset [s] as given.
    detection_index, detection_time : int / float or None
        First sample at or after ``onset_index`` with ``statistic > threshold``.
    delay_samples : int or None
        ``detection_index - onset_index``.
    delay_seconds : float or None
        ``detection_time - onset_time``.
    false_alarms : tuple of AlarmEpisode
        Episodes that start before the onset (all of them without a fault).
    """

    statistic: str
    threshold: float
    onset_index: int | None
    onset_time: float | None
    detection_index: int | None
    detection_time: float | None
    delay_samples: int | None
    delay_seconds: float | None
    false_alarms: tuple[AlarmEpisode, ...]

    @property
    def detected(self) -> bool:
        return self.detection_index is not None

    def to_json_dict(self) -> dict:
        return {"statistic": self.statistic, "threshold": self.threshold,
                "onset_index": self.onset_index, "onset_time": self.onset_time,
                "detection_index": self.detection_index, "detection_time": self.detection_time,
                "delay_samples": self.delay_samples, "delay_seconds": self.delay_seconds,
                "false_alarms": [e.to_json_dict() for e in self.false_alarms]}

    def summary(self) -> str:
        fa = (f"{len(self.false_alarms)} false alarm(s)"
              + (f", first {self.false_alarms[0].summary()}" if self.false_alarms else ""))
        if self.onset_index is None:
            return f"{self.statistic}: no fault in the record; {fa}"
        if self.detection_index is None:
            det = f"fault at {self.onset_time:.6g} s not detected"
        else:
            det = (f"fault at {self.onset_time:.6g} s detected at {self.detection_time:.6g} s, "
                   f"delay {self.delay_samples} samples ({self.delay_seconds:.6g} s)")
        return f"{self.statistic}: {det}; {fa} before the onset"


def assess_onset(name: str, statistic: np.ndarray, threshold: float, time: np.ndarray,
                 onset_time: float | None,
                 episodes: tuple[AlarmEpisode, ...] | None = None) -> OnsetAssessment:
    """Judge a statistic's alarms against a fault onset.

    Parameters
    ----------
    name : str
    statistic : (n_samples,) ndarray
    threshold : float
    time : (n_samples,) ndarray
        Increasing time stamps.
    onset_time : float or None
        The fault's onset [s]; None for a fault-free record (every episode is a false alarm).
        An onset after the last sample is an error.
    episodes : tuple of AlarmEpisode, optional
        :func:`alarm_episodes` of the same arguments, if already computed.

    Returns
    -------
    OnsetAssessment
    """
    if episodes is None:
        episodes = alarm_episodes(name, statistic, threshold, time)
    if onset_time is None:
        return OnsetAssessment(statistic=name, threshold=float(threshold), onset_index=None,
                               onset_time=None, detection_index=None, detection_time=None,
                               delay_samples=None, delay_seconds=None, false_alarms=episodes)
    if not math.isfinite(onset_time):
        raise MonitoringError(f"onset_time must be finite; got {onset_time}")
    t = np.asarray(time, dtype=float)
    k0 = int(np.searchsorted(t, onset_time, side="left"))
    if k0 >= t.size:
        raise MonitoringError(f"fault onset {onset_time:g} s is after the record's last sample "
                              f"({t[-1]:g} s)")
    false = tuple(e for e in episodes if e.start_index < k0)
    with np.errstate(invalid="ignore"):
        hits = np.flatnonzero(np.asarray(statistic[k0:], dtype=float) > threshold)
    if hits.size == 0:
        return OnsetAssessment(statistic=name, threshold=float(threshold), onset_index=k0,
                               onset_time=float(onset_time), detection_index=None,
                               detection_time=None, delay_samples=None, delay_seconds=None,
                               false_alarms=false)
    k = k0 + int(hits[0])
    return OnsetAssessment(statistic=name, threshold=float(threshold), onset_index=k0,
                           onset_time=float(onset_time), detection_index=k,
                           detection_time=float(t[k]), delay_samples=k - k0,
                           delay_seconds=float(t[k] - onset_time), false_alarms=false)


@dataclass(frozen=True, slots=True, kw_only=True)
class Calibration:
    """Thresholds from a fault-free record (the paper's rule, §VI-VII).

    Attributes
    ----------
    factor : float
        ``K``: each threshold is ``max(K * maximum, chi-square level)``.
    maxima : Mapping[str, float]
        The largest value of each statistic on the NoFault record (after the start-up).
    thresholds : Mapping[str, float]
        The calibrated threshold of each statistic.
    chi2_thresholds : Mapping[str, float]
        The level-alpha chi-square thresholds the calibrated ones replace.
    source : str or None
        Where the NoFault record came from (a file name), for reports.
    """

    factor: float
    maxima: Mapping[str, float]
    thresholds: Mapping[str, float]
    chi2_thresholds: Mapping[str, float]
    source: str | None = None

    def to_json_dict(self) -> dict:
        return {"factor": self.factor, "source": self.source, "maxima": dict(self.maxima),
                "thresholds": dict(self.thresholds),
                "chi2_thresholds": dict(self.chi2_thresholds)}

    def summary(self) -> str:
        parts = [f"{k} {self.thresholds[k]:.4g} (NoFault max {self.maxima[k]:.4g})"
                 for k in self.thresholds]
        src = f" on {self.source}" if self.source else ""
        return f"thresholds {self.factor:g} x NoFault maximum{src}: " + ", ".join(parts)


def calibrate(nofault, factor: float = PAPER_FACTOR, *, source: str | None = None) -> Calibration:
    """Thresholds at ``factor`` times the maximum of each statistic on fault-free data.

    Parameters
    ----------
    nofault : MonitorResult
        :func:`~monitoring.monitor` of a fault-free record with the model, faults and options
        (window, GLR, robust) that will be used on the data to test.
    factor : float
        ``K > 0``; the paper detects once the statistic "exceeds twice the maximum value ...
        due to mismodeling under the null hypothesis" (default 2).
    source : str, optional
        A name of the NoFault record for reports.

    Returns
    -------
    Calibration

    Notes
    -----
    ``h_s = max(K max_t W_s(t), h_s^chi2)`` for each statistic ``s`` (cumulative, window, GLR,
    robust) the result carries, the maximum over the samples after the start-up.  The floor at
    the chi-square level keeps a well-calibrated model's threshold from falling below the
    level-alpha one.
    """
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
        raise MonitoringError(f"factor must be a positive number; got {factor!r}")
    maxima, thresholds, chi2 = {}, {}, {}
    for name, values, level in nofault.statistic_paths():
        finite = values[np.isfinite(values)]
        if finite.size == 0:
            raise MonitoringError(f"the NoFault {name} statistic is undefined everywhere")
        mx = float(finite.max())
        maxima[name] = mx
        chi2[name] = float(level)
        thresholds[name] = max(float(factor) * mx, float(level))
    return Calibration(factor=float(factor), maxima=types.MappingProxyType(maxima),
                       thresholds=types.MappingProxyType(thresholds),
                       chi2_thresholds=types.MappingProxyType(chi2), source=source)


@dataclass(frozen=True, slots=True, kw_only=True)
class BlockCalibrationTest:
    """Is the score statistic chi-square on fault-free samples?  An exact test.

    Attributes
    ----------
    statistic : float
        ``sum_b W_b`` over the blocks.
    df : int
        ``n_blocks * d``.
    pvalue : float
        ``chi2.sf(statistic, df)``.
    n_blocks, block_length : int
    block_statistics : (n_blocks,) ndarray
    share_over_level : float
        Fraction of the tested samples where the cumulative ``W_U`` exceeds the chi-square
        level (a descriptive figure: under H0 its mean is alpha but its spread is wide, so it
        is not the test).
    first_index, stop_index : int
        The tested samples are ``first_index <= t < stop_index``.
    """

    statistic: float
    df: int
    pvalue: float
    n_blocks: int
    block_length: int
    block_statistics: np.ndarray
    share_over_level: float
    first_index: int
    stop_index: int

    def to_json_dict(self) -> dict:
        return {"statistic": self.statistic, "df": self.df, "pvalue": self.pvalue,
                "n_blocks": self.n_blocks, "block_length": self.block_length,
                "share_over_level": self.share_over_level, "first_index": self.first_index,
                "stop_index": self.stop_index}


def block_calibration_test(score_obs: np.ndarray, information_obs: np.ndarray,
                           used: np.ndarray, *, stop: int | None = None, n_blocks: int = 20,
                           min_block: int = 100, W_U: np.ndarray | None = None,
                           level: float | None = None) -> BlockCalibrationTest | None:
    """Test that the per-sample scores are calibrated on samples known to be fault-free.

    Parameters
    ----------
    score_obs : (n_samples, d) ndarray
    information_obs : (n_samples, d, d) ndarray
        Expected per-sample information ``I_t``.
    used : (n_samples,) bool ndarray
        Samples after the start-up.
    stop : int, optional
        Test the used samples before this index only (a fault's onset).
    n_blocks : int
        Number of consecutive blocks (fewer when the samples are short).
    min_block : int
        Least block length; None is returned when even two blocks do not fit.
    W_U : (n_samples,) ndarray, optional
    level : float, optional
        With both: also the share of tested samples with ``W_U > level``.

    Returns
    -------
    BlockCalibrationTest or None

    Notes
    -----
    Cut the tested samples into ``B`` consecutive blocks; block ``b`` has score ``U_b`` and
    information ``I_b`` (sums of ``s_t`` and ``I_t`` over the block), and ``W_b = U_b' I_b^-1
    U_b``.  Under H0 with a correct linear Gaussian model, given the inputs, ``U_b ~ N(0, I_b)``
    exactly and the blocks are independent (the innovations are white), so ``sum_b W_b ~
    chi2(B d)`` (eq. 11 blockwise).  Mismodelling makes the block scores drift and the sum
    far too large.  Unlike the share of samples over the level, whose null distribution for the
    cumulative statistic is wide (the cumulative path is a normalised random walk), this has an
    exact level.
    """
    idx = np.flatnonzero(used[:stop] if stop is not None else used)
    if idx.size < 2 * min_block:
        return None
    B = int(min(n_blocks, idx.size // min_block))
    L = idx.size // B
    idx = idx[:B * L]
    first, last = int(idx[0]), int(idx[-1]) + 1
    s = score_obs[idx]
    it = information_obs[idx]
    d = s.shape[1]
    Ub = s.reshape(B, L, d).sum(axis=1)
    Ib = it.reshape(B, L, d, d).sum(axis=1)
    Wb = quad_inv(Ub, Ib)
    if not np.all(np.isfinite(Wb)):
        return None
    stat = float(Wb.sum())
    share = math.nan
    if W_U is not None and level is not None:
        with np.errstate(invalid="ignore"):
            share = float(np.mean(W_U[idx] > level))
    return BlockCalibrationTest(statistic=stat, df=B * d, pvalue=float(scipy.stats.chi2.sf(stat, B * d)),
                                n_blocks=B, block_length=L, block_statistics=Wb,
                                share_over_level=share, first_index=first, stop_index=last)
