"""Batch fault monitoring: the score statistic as a time series (eqs. 11-12, §VI-X).

:func:`monitor` scores a record with a baseline model and a set of fault
parameterisations and returns an immutable :class:`MonitorResult` holding

* the cumulative joint statistic ``W_U(N) = U(N)' I(N)^-1 U(N)`` (eq. 11)
  with its chi-square(d) p-value and alarm,
* the marginal test of each fault ``U_a^2 / I_aa`` and the nuisance-projected
  test ``(U_a - I_ar I_rr^-1 U_r)^2 / (I_aa - I_ar I_rr^-1 I_ra)`` (§VIII),
  with the score correlation ``I_ab / sqrt(I_aa I_bb)`` implied by the
  information (not assumed zero),
* optionally a sliding-window statistic and a window-limited GLR over the
  onset time (unknown onset),
* standardised per-sample score contributions with robust outlier flags and
  a Huber-robust statistic (§X).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.stats

from identification import InnovationsModel

from ._alarms import (
    STATISTICS,
    AlarmEpisode,
    BlockCalibrationTest,
    OnsetAssessment,
    alarm_episodes,
    assess_onset,
    block_calibration_test,
)
from ._errors import MonitoringError, SingularInformationWarning
from ._faults import Fault
from ._score import FaultModel
from ._stats import (
    SINGULAR_TOL,
    first_crossing,
    glr_statistic,
    huber_kappa,
    projected_statistics,
    quad_inv,
    window_statistic,
)

__all__ = ["monitor", "MonitorResult", "Detection", "OutlierReport", "check_information"]

NEAR_SINGULAR_TOL = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class Detection:
    """An alarm of one statistic.

    Attributes
    ----------
    statistic : str
        Which statistic (``cumulative``, ``window``, ``glr``, ``robust``).
    threshold : float
    index : int or None
        First sample index with ``statistic > threshold``; None: no alarm.
    time : float or None
        ``time[index]``.
    onset_index : int or None
        For the GLR: the maximising segment start at the alarm.
    onset_time : float or None
    """

    statistic: str
    threshold: float
    index: int | None
    time: float | None
    onset_index: int | None = None
    onset_time: float | None = None

    def to_json_dict(self) -> dict:
        out = {"statistic": self.statistic, "threshold": self.threshold, "index": self.index,
               "time": self.time}
        if self.onset_index is not None:
            out.update(onset_index=self.onset_index, onset_time=self.onset_time)
        return out

    def summary(self) -> str:
        if self.index is None:
            return f"{self.statistic}: no alarm (threshold {self.threshold:.4g})"
        s = (f"{self.statistic}: alarm at index {self.index} (time {self.time:.6g}), "
             f"threshold {self.threshold:.4g}")
        if self.onset_index is not None:
            s += f", estimated onset index {self.onset_index} (time {self.onset_time:.6g})"
        return s


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class OutlierReport:
    """Standardised per-sample score contributions and robust flags (§X, Fig. 6).

    Attributes
    ----------
    z : (n_samples, d) ndarray
        Standardised per-sample scores ``z_ta = s_ta / sqrt(I_t,aa)``: given
        the inputs, ``s_ta ~ N(0, I_t,aa)`` under H0 (linear Gaussian), so
        ``z_ta ~ N(0, 1)`` exactly, whatever the leverage of the sample
        (zero where ``I_t,aa = 0`` and in the burn-in).
    gradient : (n_samples, d) ndarray
        The per-sample gradient in units of the average information,
        ``s_ta / sqrt(Ibar_aa)``, ``Ibar = I(N) / N_used`` (the paper's Fig. 6).
    center, scale : (d,) ndarray
        Median and ``1.4826 * MAD`` of ``z`` over the used samples.
    threshold : float
        A sample is flagged when ``max_a |z_ta - center_a| / scale_a > threshold``.
    flagged : (k,) int ndarray
        Indices of the flagged samples, increasing.
    """

    z: np.ndarray
    gradient: np.ndarray
    center: np.ndarray
    scale: np.ndarray
    threshold: float
    flagged: np.ndarray

    def summary(self) -> str:
        return (f"{self.flagged.size} sample(s) flagged (robust |z| > {self.threshold:g} "
                f"MAD-sigmas): {self.flagged[:20].tolist()}"
                + (" ..." if self.flagged.size > 20 else ""))


@dataclass(frozen=True, kw_only=True, eq=False)
class MonitorResult:
    """Score-statistic monitoring of one record; immutable.

    Attributes
    ----------
    fault_names : tuple of str
        The ``d`` faults, in the order given.
    time : (n_samples,) ndarray
    burn_in : int
    n_used : (n_samples,) int ndarray
        Samples entering the sums up to and including t.
    information_kind : str
        ``expected`` or ``observed``.
    score_obs : (n_samples, d) ndarray
        Per-sample scores ``s_t``.
    information_obs : (n_samples, d, d) ndarray
        Per-sample information ``I_t``.
    U : (n_samples, d) ndarray
        Cumulative score ``U(t) = sum_{burn_in <= k <= t} s_k``.
    information : (n_samples, d, d) ndarray
        Cumulative information ``I(t)``.
    W_U : (n_samples,) ndarray
        Joint statistic ``U(t)' I(t)^-1 U(t)`` (eq. 11); NaN until ``I(t)``
        is non-singular (before the first used samples).
    W_marginal, W_projected : (n_samples, d) ndarray
        ``U_a^2 / I_aa`` and the nuisance-projected statistic of each fault.
    information_per_sample : (d, d) ndarray
        ``I_s = I(N) / N_used`` (eq. 12).
    score_correlation : (d, d) ndarray
        ``I_ab / sqrt(I_aa I_bb)`` of the final information: the correlation
        of the fault scores (and ``rho^2`` that of the marginal chi-square
        statistics under H0).
    theta_hat : (d,) ndarray
        One-step estimate ``theta0 + I(N)^-1 U(N)``.
    alpha : float
    df : int
        ``d``.
    threshold : float
        The threshold of the cumulative statistic in use: ``chi2_threshold``
        unless ``thresholds`` were given to :func:`monitor` (e.g. from
        :func:`calibrate`).
    chi2_threshold : float
        ``chi2.isf(alpha, d)``: the pointwise level-alpha threshold of the
        cumulative, windowed and robust statistics.
    threshold_source : str
        ``chi2`` or ``given``.
    statistic, pvalue : float
        ``W_U(N)`` and ``chi2.sf(W_U(N), d)``.
    pvalue_marginal, pvalue_projected : (d,) ndarray
        Chi-square(1) p-values of the final marginal and projected statistics.
    alarm : Detection
        First crossing of ``W_U`` over ``threshold``.
    window : int or None
    W_window : (n_samples,) ndarray or None
        Sliding-window statistic over the last ``window`` samples.
    window_alarm : Detection or None
    glr_max_window, glr_min_window : int or None
    W_glr, glr_onset : (n_samples,) ndarray or None
        ``max_k W(k..t)`` over ``k in [t-L+1, t-m+1]`` and the maximiser.
    glr_threshold : float or None
        The GLR threshold in use; by default ``glr_chi2_threshold``.
    glr_chi2_threshold : float or None
        Bonferroni threshold ``chi2.isf(alpha / (L - m + 1), d)``: at each
        t the probability that any of the ``L - m + 1`` segment statistics
        exceeds it is at most alpha under H0.
    glr_alarm : Detection or None
    outliers : OutlierReport
        Computed on first access (median/MAD over the record) with
        ``outlier_threshold``.
    huber_c : float or None
    W_robust : (n_samples,) ndarray or None
        Robust statistic ``U~' I~^-1 U~``: the whitened innovations are
        Huber-clipped, ``s~_t = -de_t' psi_c(e_t)``, ``psi_c(e) = clip(e, -c, c)``,
        and the flagged samples (``outliers``) get weight zero; the
        information is adjusted consistently, ``I~ = kappa(c) sum_(t not
        flagged) I_t`` with ``kappa(c) = E psi_c(Z)^2`` (given the inputs,
        ``Var s~_t = kappa(c) I_t`` exactly under Gaussian H0), so ``W~`` stays
        chi-square(d) under H0 while any one sample moves ``U~`` by at most
        ``c |de_t|``.
    robust_alarm : Detection or None
    """

    fault_names: tuple[str, ...]
    fault_descriptions: tuple[str, ...]
    time: np.ndarray
    burn_in: int
    n_used: np.ndarray
    information_kind: str
    score_obs: np.ndarray
    information_obs: np.ndarray
    U: np.ndarray
    information: np.ndarray
    W_U: np.ndarray
    W_marginal: np.ndarray
    W_projected: np.ndarray
    information_per_sample: np.ndarray
    score_correlation: np.ndarray
    theta0: np.ndarray
    theta_hat: np.ndarray
    alpha: float
    df: int
    threshold: float
    chi2_threshold: float
    threshold_source: str
    statistic: float
    pvalue: float
    pvalue_marginal: np.ndarray
    pvalue_projected: np.ndarray
    alarm: Detection
    outlier_threshold: float = 5.0
    window: int | None = None
    W_window: np.ndarray | None = None
    window_alarm: Detection | None = None
    glr_max_window: int | None = None
    glr_min_window: int | None = None
    W_glr: np.ndarray | None = None
    glr_onset: np.ndarray | None = None
    glr_threshold: float | None = None
    glr_chi2_threshold: float | None = None
    glr_alarm: Detection | None = None
    huber_c: float | None = None
    W_robust: np.ndarray | None = None
    robust_alarm: Detection | None = None
    precomputed_outliers: OutlierReport | None = None

    @functools.cached_property
    def outliers(self) -> OutlierReport:
        """Standardised per-sample scores and robust flags (§X, Fig. 6)."""
        if self.precomputed_outliers is not None:
            return self.precomputed_outliers
        used = np.diff(np.concatenate([[0], self.n_used])) > 0
        return _outliers(self.score_obs, self.information_obs, self.information_per_sample,
                         used, self.outlier_threshold)

    @property
    def detections(self) -> tuple[Detection, ...]:
        return tuple(d for d in (self.alarm, self.window_alarm, self.glr_alarm,
                                 self.robust_alarm) if d is not None)

    @property
    def used(self) -> np.ndarray:
        """(n_samples,) bool: the samples that enter the sums (after the start-up)."""
        return np.diff(np.concatenate([[0], self.n_used])) > 0

    def statistic_paths(self) -> Iterator[tuple[str, np.ndarray, float]]:
        """``(name, values, chi-square threshold)`` of each statistic present, in report order.

        Names are those of :data:`monitoring.STATISTICS` (cumulative, window, glr, robust).
        """
        paths = {"cumulative": (self.W_U, self.chi2_threshold),
                 "window": (self.W_window, self.chi2_threshold),
                 "glr": (self.W_glr, self.glr_chi2_threshold),
                 "robust": (self.W_robust, self.chi2_threshold)}
        for name in STATISTICS:
            values, level = paths[name]
            if values is not None:
                yield name, values, float(level)

    def thresholds_in_use(self) -> dict[str, float]:
        """The alarm threshold of each statistic present."""
        return {d.statistic: d.threshold for d in self.detections}

    def episodes(self, statistic: str = "cumulative") -> tuple[AlarmEpisode, ...]:
        """Every alarm episode (start, end, peak) of one statistic at its threshold in use."""
        for name, values, _ in self.statistic_paths():
            if name == statistic:
                return alarm_episodes(name, values, self.thresholds_in_use()[name], self.time)
        raise MonitoringError(f"no {statistic!r} statistic in this result; present: "
                              f"{[n for n, _, _ in self.statistic_paths()]}")

    def assess(self, onset_time: float | None) -> tuple[OnsetAssessment, ...]:
        """Each statistic's alarms against a fault onset [s] (None: a fault-free record).

        The detection delay is from the onset to the first sample at or after it over the
        threshold in use; episodes starting before the onset are false alarms.
        """
        thr = self.thresholds_in_use()
        return tuple(assess_onset(name, values, thr[name], self.time, onset_time)
                     for name, values, _ in self.statistic_paths())

    def calibration_test(self, onset_time: float | None = None, *, n_blocks: int = 20
                         ) -> BlockCalibrationTest | None:
        """:func:`~monitoring.block_calibration_test` on the samples before ``onset_time``.

        None when fewer than two blocks of 100 samples are available or the information is
        observed (the test needs the expected information).
        """
        if self.information_kind != "expected":
            return None
        stop = None if onset_time is None else int(np.searchsorted(self.time, onset_time))
        return block_calibration_test(self.score_obs, self.information_obs, self.used,
                                      stop=stop, n_blocks=n_blocks, W_U=self.W_U,
                                      level=self.chi2_threshold)

    def to_json_dict(self) -> dict:
        """The figures of :meth:`summary` as JSON-ready values (no per-sample arrays)."""
        names = list(self.fault_names)
        return {
            "faults": names,
            "fault_descriptions": list(self.fault_descriptions),
            "df": self.df,
            "alpha": self.alpha,
            "burn_in": self.burn_in,
            "information": self.information_kind,
            "threshold": self.threshold,
            "chi2_threshold": self.chi2_threshold,
            "threshold_source": self.threshold_source,
            "thresholds": self.thresholds_in_use(),
            "n_samples": int(self.time.shape[0]),
            "n_used": int(self.n_used[-1]),
            "statistic": self.statistic,
            "pvalue": self.pvalue,
            "statistic_marginal": dict(zip(names, self.W_marginal[-1].tolist())),
            "statistic_projected": dict(zip(names, self.W_projected[-1].tolist())),
            "theta_hat": dict(zip(names, self.theta_hat.tolist())),
            "information_per_sample": self.information_per_sample.tolist(),
            "score_correlation": self.score_correlation.tolist(),
            "alarm_time": self.alarm.time,
            "alarm_index": self.alarm.index,
            "window_alarm": None if self.window_alarm is None else self.window_alarm.to_json_dict(),
            "glr_alarm": None if self.glr_alarm is None else self.glr_alarm.to_json_dict(),
            "glr_threshold": self.glr_threshold,
            "robust_alarm": None if self.robust_alarm is None else self.robust_alarm.to_json_dict(),
            "robust_statistic": (None if self.W_robust is None or not math.isfinite(self.W_robust[-1])
                                 else float(self.W_robust[-1])),
            "flagged_samples": self.outliers.flagged.tolist(),
        }

    def columns(self) -> dict[str, np.ndarray]:
        """The time series as named columns (the CLI's SCORES file)."""
        cols: dict[str, np.ndarray] = {"time": self.time, "W_U": self.W_U}
        for a, nm in enumerate(self.fault_names):
            cols[f"W_U[{nm}]"] = self.W_marginal[:, a]
        for a, nm in enumerate(self.fault_names):
            cols[f"W_proj[{nm}]"] = self.W_projected[:, a]
        if self.W_window is not None:
            cols["W_window"] = self.W_window
        if self.W_glr is not None:
            cols["W_glr"] = self.W_glr
            cols["glr_onset"] = self.glr_onset.astype(float)
        if self.W_robust is not None:
            cols["W_robust"] = self.W_robust
        for a, nm in enumerate(self.fault_names):
            cols[f"score[{nm}]"] = self.score_obs[:, a]
        for a, nm in enumerate(self.fault_names):
            cols[f"z[{nm}]"] = self.outliers.z[:, a]
        cols["flagged"] = np.isin(np.arange(self.time.shape[0]), self.outliers.flagged).astype(float)
        return cols

    def summary(self) -> str:
        d = self.df
        n = int(self.n_used[-1])
        lines = [
            "Score-statistic monitoring (Larimore eqs. 4-12)",
            f"  faults            : {', '.join(self.fault_descriptions)}",
            f"  samples used      : {n} (burn-in {self.burn_in}), information {self.information_kind}",
            f"  W_U(N)            : {self.statistic:.6g}   chi2({d}) p = {self.pvalue:.4g}",
            f"  threshold         : {self.threshold:.6g}" + (
                f" (chi2 level at a={self.alpha:g})" if self.threshold_source == "chi2" else
                f" (given; chi2 level at a={self.alpha:g}: {self.chi2_threshold:.6g})"),
        ]
        for a, nm in enumerate(self.fault_names):
            lines.append(
                f"  [{nm}] marginal {self.W_marginal[-1, a]:.6g} (p {self.pvalue_marginal[a]:.4g}),"
                f" projected {self.W_projected[-1, a]:.6g} (p {self.pvalue_projected[a]:.4g}),"
                f" theta_hat {self.theta_hat[a]:.6g}")
        lines.append("  I_s               : " + np.array2string(
            self.information_per_sample, precision=6, separator=", ").replace("\n", ""))
        if d > 1:
            lines.append("  score correlation : " + np.array2string(
                self.score_correlation, precision=4, separator=", ").replace("\n", ""))
        for det in self.detections:
            lines.append("  " + det.summary())
        lines.append("  " + self.outliers.summary())
        return "\n".join(lines)


def check_information(info: np.ndarray, faults: Sequence[Fault]) -> None:
    """Raise :class:`MonitoringError` naming the faults the data cannot see.

    A fault with zero information, or a set whose information matrix is
    singular (smallest eigenvalue of the correlation form below
    ``SINGULAR_TOL = 1e-10``), makes ``W_U`` undefined: error.  Below
    ``NEAR_SINGULAR_TOL = 1e-6`` a :class:`SingularInformationWarning` is
    issued (the joint test is fine, the projected tests have no power).
    """
    d = info.shape[0]
    diag = np.diag(info)
    scale = max(float(np.max(np.abs(diag))), 1e-300)
    zero = [f.description for f, v in zip(faults, diag) if not v > 1e-14 * scale or v <= 0]
    if zero:
        raise MonitoringError(
            f"singular information: the data cannot see fault(s) {zero} (zero Fisher "
            "information: channel constant or absent from the model's response)")
    if d > 1:
        sd = np.sqrt(diag)
        corr = info / np.outer(sd, sd)
        w, v = np.linalg.eigh(corr)
        involved = [faults[i].description for i in np.flatnonzero(np.abs(v[:, 0]) > 0.1)]
        if w[0] <= SINGULAR_TOL:
            raise MonitoringError(
                f"singular information: faults {involved} are not distinguishable on these "
                f"data (smallest eigenvalue of the information correlation {w[0]:.3g})")
        if w[0] <= NEAR_SINGULAR_TOL:
            warnings.warn(
                f"nearly singular information: faults {involved} are barely distinguishable "
                f"(smallest eigenvalue of the information correlation {w[0]:.3g}); the "
                "projected tests have little power", SingularInformationWarning, stacklevel=3)


def monitor(model: InnovationsModel, faults: Sequence[Fault], y: np.ndarray, u: np.ndarray, *,
            time: np.ndarray | None = None, burn_in: int | None = None,
            initial_covariance: np.ndarray | None = None, information: str = "expected",
            alpha: float = 0.01, window: int | None = None,
            glr_window: int | None = None, glr_min_window: int = 1,
            robust: bool = False, huber_c: float = 2.0,
            outlier_threshold: float = 5.0,
            thresholds: Mapping[str, float] | None = None) -> MonitorResult:
    """Score-statistic monitoring of a record.

    Parameters
    ----------
    model : InnovationsModel
        Baseline model.
    faults : sequence of Fault
        The ``d`` fault parameters (see :func:`output_bias` etc.).
    y : (n_samples, p) array_like
        Outputs in the model's output order.
    u : (n_samples, n_channels) array_like
        Raw inputs in the model's channel order.
    time : (n_samples,) array_like, optional
        Time stamps (sample index times the model's sample time by default).
    burn_in : int, optional
        Discarded start-up samples: by default :func:`startup_samples` of the
        model (the paper's 29, or more while the predictor still remembers
        its zero initial state); 0 with ``initial_covariance``.
    initial_covariance : (n, n) array_like, optional
        Time-varying Kalman start-up from ``P0`` instead of the burn-in.
    information : {'expected', 'observed'}
        Which information enters ``W_U``.
    alpha : float
        Level of the pointwise thresholds.
    window : int, optional
        Sliding-window length ``L`` for an additional windowed statistic.
    glr_window, glr_min_window : int, optional
        ``L`` and ``m`` of the window-limited GLR over the onset.
    robust : bool
        Also compute the Huber-robust statistic.
    huber_c : float
        Clipping constant of the whitened innovations (default 2: 99 %
        efficiency for a bias, ``(2 Phi(c) - 1)^2 / kappa(c)``).
    outlier_threshold : float
        Flag threshold in robust (median/MAD) standard deviations.
    thresholds : mapping of str to float, optional
        Alarm thresholds by statistic name (``cumulative``, ``window``,
        ``glr``, ``robust``) replacing the chi-square ones, e.g.
        ``calibrate(nofault_result).thresholds`` (the paper's rule, §VI);
        a statistic not named keeps its chi-square threshold.

    Returns
    -------
    MonitorResult

    Raises
    ------
    MonitoringError
        Unknown fault channel, data not matching the model, NaN/inf in the
        data or the time stamps, or singular information (a fault the data
        cannot see).

    Notes
    -----
    ``W_U(t) = U(t)' I(t)^-1 U(t)`` (eq. 11) with ``U(t) = sum s_k`` and
    ``I(t) = sum I_k`` over ``burn_in <= k <= t``: chi-square(d) under H0,
    noncentral with noncentrality ``N dtheta' I_s dtheta`` under a fault
    present from the start (eq. 12), so its mean grows as ``d + N delta_s``.
    """
    if information not in ("expected", "observed"):
        raise MonitoringError(f"information must be 'expected' or 'observed'; got {information!r}")
    if not (0 < alpha < 1):
        raise MonitoringError(f"alpha must be in (0, 1); got {alpha}")
    if not (outlier_threshold > 0 and math.isfinite(outlier_threshold)):
        raise MonitoringError(f"outlier_threshold must be positive; got {outlier_threshold}")
    if robust and information != "expected":
        raise MonitoringError("the robust statistic uses the expected information; "
                              "use information='expected'")
    given = _check_thresholds(thresholds, window=window is not None,
                              glr=glr_window is not None, robust=robust)
    fm = FaultModel(model, faults, burn_in=burn_in, initial_covariance=initial_covariance)
    y, u = fm.check_data(y, u)
    t_arr = _time_stamps(time, y.shape[0], model.sample_time)
    ev = fm.evaluate(y, u, second=information == "observed", checked=True)
    s = ev.score_obs()
    info_t = ev.information_obs(information)
    d = fm.n_params
    cum = _cumulative(s, info_t, ev.used, fm)
    chi2_thr = float(scipy.stats.chi2.isf(alpha, d))
    thr = given.get("cumulative", chi2_thr)
    stat = float(cum["W_U"][-1])
    kw: dict = {}
    if window is not None:
        kw.update(_windowed(s, info_t, window, given.get("window", chi2_thr), t_arr))
    if glr_window is not None:
        kw.update(_glr(s, info_t, glr_window, glr_min_window, alpha, d, given.get("glr"), t_arr))
    if robust:
        kw.update(_robust(ev, s, info_t, cum["information_per_sample"], huber_c,
                          outlier_threshold, given.get("robust", chi2_thr), t_arr))
    W_marg, W_proj = cum["W_marginal"], cum["W_projected"]
    return MonitorResult(
        fault_names=fm.names, fault_descriptions=tuple(f.description for f in fm.faults),
        time=t_arr, burn_in=fm.burn_in, information_kind=information, score_obs=s,
        information_obs=info_t, **cum, theta0=fm.theta0, alpha=float(alpha), df=d,
        threshold=thr, chi2_threshold=chi2_thr, threshold_source="given" if given else "chi2",
        statistic=stat, pvalue=float(scipy.stats.chi2.sf(stat, d)),
        pvalue_marginal=scipy.stats.chi2.sf(W_marg[-1], 1),
        pvalue_projected=scipy.stats.chi2.sf(np.maximum(W_proj[-1], 0.0), 1),
        alarm=_detection("cumulative", cum["W_U"], thr, t_arr),
        outlier_threshold=float(outlier_threshold), **kw)


def _time_stamps(time: np.ndarray | None, n_s: int, sample_time: float) -> np.ndarray:
    """The record's time stamps, checked; the model's sample grid by default."""
    if time is None:
        return np.arange(n_s) * sample_time
    t_arr = np.asarray(time, dtype=float).reshape(-1)
    if t_arr.shape != (n_s,):
        raise MonitoringError(f"time must have {n_s} entries; got {t_arr.shape[0]}")
    bad = np.flatnonzero(~np.isfinite(t_arr))
    if bad.size:
        raise MonitoringError(
            f"time contains NaN or inf (first at index {bad[0]}); alarm times would be NaN")
    return t_arr


def _cumulative(s: np.ndarray, info_t: np.ndarray, used: np.ndarray, fm: FaultModel) -> dict:
    """The cumulative joint, marginal and projected statistics (eq. 11, §VIII) and the
    per-sample information, score correlation and one-step estimate at the end."""
    U = np.cumsum(s, axis=0)
    info = np.cumsum(info_t, axis=0)
    check_information(info[-1], fm.faults)
    W = quad_inv(U, info)
    diag = np.einsum("taa->ta", info)
    with np.errstate(invalid="ignore", divide="ignore"):
        W_marg = np.where(diag > 0, U * U / diag, np.nan)
    if U.shape[1] == 2:  # W_{a|b} = W_joint - W_b (partitioned inverse)
        W_proj = np.stack([W - W_marg[:, 1], W - W_marg[:, 0]], axis=1)
    else:
        W_proj = projected_statistics(U, info, W)
    n_used = np.cumsum(used)
    sd = np.sqrt(np.diag(info[-1]))
    return {"U": U, "information": info, "W_U": W, "W_marginal": W_marg, "W_projected": W_proj,
            "n_used": n_used, "information_per_sample": info[-1] / int(n_used[-1]),
            "score_correlation": info[-1] / np.outer(sd, sd),
            "theta_hat": fm.theta0 + np.linalg.solve(info[-1], U[-1])}


def _windowed(s: np.ndarray, info_t: np.ndarray, window: int, threshold: float,
              t_arr: np.ndarray) -> dict:
    """The sliding-window statistic over the last ``window`` samples and its alarm."""
    if int(window) != window or window < 1:
        raise MonitoringError(f"window must be a positive integer; got {window!r}")
    Ww = window_statistic(s, info_t, int(window))
    return {"window": int(window), "W_window": Ww,
            "window_alarm": _detection("window", Ww, threshold, t_arr)}


def _glr(s: np.ndarray, info_t: np.ndarray, glr_window: int, glr_min_window: int, alpha: float,
         d: int, threshold: float | None, t_arr: np.ndarray) -> dict:
    """The window-limited GLR over the onset, its Bonferroni threshold and its alarm."""
    if int(glr_window) != glr_window or not (1 <= glr_min_window <= glr_window):
        raise MonitoringError(
            f"need integers 1 <= glr_min_window <= glr_window; got {glr_min_window}, "
            f"{glr_window}")
    Wg, onset = glr_statistic(s, info_t, int(glr_window), int(glr_min_window))
    n_tests = int(glr_window) - int(glr_min_window) + 1
    gchi2 = float(scipy.stats.chi2.isf(alpha / n_tests, d))
    gthr = gchi2 if threshold is None else threshold
    det = _detection("glr", Wg, gthr, t_arr)
    if det.index is not None:
        k = int(onset[det.index])
        det = Detection(statistic="glr", threshold=gthr, index=det.index, time=det.time,
                        onset_index=k, onset_time=float(t_arr[k]))
    return {"glr_max_window": int(glr_window), "glr_min_window": int(glr_min_window),
            "W_glr": Wg, "glr_onset": onset, "glr_threshold": gthr, "glr_chi2_threshold": gchi2,
            "glr_alarm": det}


def _robust(ev, s: np.ndarray, info_t: np.ndarray, Is: np.ndarray, huber_c: float,
            outlier_threshold: float, threshold: float, t_arr: np.ndarray) -> dict:
    """The Huber-robust statistic with the flagged outliers at weight zero (§X)."""
    kappa = huber_kappa(huber_c)
    e_clip = np.clip(ev.e, -huber_c, huber_c)
    s_rob = -np.einsum("tap,tp->ta", ev.de, e_clip)
    s_rob[~ev.used] = 0.0
    flagged = _outliers(s, info_t, Is, ev.used, outlier_threshold)
    i_rob = info_t.copy()
    s_rob[flagged.flagged] = 0.0
    i_rob[flagged.flagged] = 0.0
    Wr = quad_inv(np.cumsum(s_rob, axis=0), kappa * np.cumsum(i_rob, axis=0))
    return {"huber_c": float(huber_c), "W_robust": Wr,
            "robust_alarm": _detection("robust", Wr, threshold, t_arr),
            "precomputed_outliers": flagged}


def _check_thresholds(thresholds: Mapping[str, float] | None, *, window: bool, glr: bool,
                      robust: bool) -> dict[str, float]:
    """Validate :func:`monitor`'s ``thresholds``: known, computed statistics, positive values."""
    if thresholds is None:
        return {}
    if not isinstance(thresholds, Mapping):
        raise MonitoringError(f"thresholds must map statistic names to numbers; got "
                              f"{type(thresholds).__name__}")
    present = {"cumulative": True, "window": window, "glr": glr, "robust": robust}
    out = {}
    for name, value in thresholds.items():
        if name not in present:
            raise MonitoringError(f"thresholds: unknown statistic {name!r}; expected one of "
                                  f"{', '.join(STATISTICS)}")
        if not present[name]:
            raise MonitoringError(f"thresholds: a {name!r} threshold was given but that "
                                  "statistic is not computed")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not (math.isfinite(value) and value > 0):
            raise MonitoringError(f"thresholds[{name!r}] must be a positive number; got {value!r}")
        out[name] = float(value)
    return out


def _detection(name: str, stat: np.ndarray, thr: float, t: np.ndarray) -> Detection:
    i = first_crossing(stat, thr)
    return Detection(statistic=name, threshold=thr, index=i,
                     time=None if i is None else float(t[i]))


def _outliers(s: np.ndarray, info_t: np.ndarray, Is: np.ndarray, used: np.ndarray,
              threshold: float) -> OutlierReport:
    if not (threshold > 0 and math.isfinite(threshold)):
        raise MonitoringError(f"outlier threshold must be positive; got {threshold}")
    it = np.einsum("taa->ta", info_t)
    z = np.zeros_like(s)
    pos = it > 0
    z[pos] = s[pos] / np.sqrt(it[pos])
    grad = s / np.sqrt(np.diag(Is))
    zu = z[used]
    center = np.median(zu, axis=0)
    scale = 1.4826 * np.median(np.abs(zu - center), axis=0)
    scale = np.where(scale > 0, scale, np.std(zu, axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    r = np.max(np.abs(z - center) / scale, axis=1)
    flagged = np.flatnonzero((r > threshold) & used)
    return OutlierReport(z=z, gradient=grad, center=center, scale=scale, threshold=float(threshold),
                         flagged=flagged)
