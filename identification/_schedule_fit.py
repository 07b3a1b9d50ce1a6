"""Maximum-likelihood estimate of a delay schedule's coefficients, with standard errors and the
likelihood-ratio test against a constant delay (§II, for the variable delay of
:mod:`identification._schedule`).

For coefficients ``c`` the variable delay is ``v_c(t) = clip(c' f(t), 0, v_max)`` and the NARX of
the delay tests (:mod:`identification._delays`) is fitted with the scheduled channels read behind
it::

    y(t) = sum_{i=1..na} a_i y(t-i) + sum_{j sched} sum_{k=1..W} b_jk u_j'(t - k)
           + sum_{j other} sum_{k=1..W} b_jk u_j(t - k) + e(t),    u_j'(s) = u_j(s - v_c(s))

on the standardised channels (``u'`` read between samples as the model reads it,
:func:`~identification._schedule.fractional_delay`), the same rows for every ``c``.  The Gaussian profile
log-likelihood is ``l(c) = -N/2 ln det S(c)`` with ``S(c)`` the residual covariance.  A wrong ``c``
moves the scheduled response in time as the operating point moves, which no constant lag window
can absorb, so ``c`` is identified; the window's start (the constant part of the delay) is left to
the sequential tests that run on the channels once ``v(t)`` is removed.  The estimate maximises
``l`` (a grid over the range each feature can span, then Nelder-Mead); its covariance is the
inverse of the observed information ``-d^2 l / dc^2`` (central differences, step about one
standard error); ``LR = 2 (l(c_hat) - l(0))`` tests the schedule against the constant delay it contains
(``c = 0``): against ``0.5 chi2(0) + 0.5 chi2(1)`` for one feature of one sign (``c = 0`` is then
on the boundary, every ``c`` of the other sign clipping to ``v = 0``; Self & Liang 1987), against
``chi2(k)`` otherwise (conservative where ``c = 0`` is a vertex of the clipped region).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import linalg, optimize, stats

from ._errors import DataError, IdentificationError
from ._expression import parse_expression
from ._schedule import DelaySchedule, delay_form

__all__ = ["ScheduleSpec", "ScheduleEstimate", "estimate_schedule", "schedule_spec"]

#: Largest variable delay (samples) a schedule may reach by default (the engine's reaches 34).
DEFAULT_SCHEDULE_MAX = 60


@dataclass(frozen=True, slots=True, kw_only=True)
class ScheduleSpec:
    """What to schedule and on what; immutable (see :func:`schedule_spec`).

    Attributes
    ----------
    inputs : tuple of str
    features : tuple of str
        Expressions over the input channels.
    max_delay : float
        Clip of the variable delay (samples).
    """

    inputs: tuple[str, ...]
    features: tuple[str, ...]
    max_delay: float = DEFAULT_SCHEDULE_MAX


def schedule_spec(value: Any, input_names: Sequence[str]) -> ScheduleSpec | None:
    """A :class:`ScheduleSpec` from what :func:`identification.identify` takes.

    Parameters
    ----------
    value : None, ScheduleSpec or mapping
        ``{"inputs": [...] or "all", "features": ["120/rpm", ...], "max_delay": 60}``.
    input_names : sequence of str

    Raises
    ------
    IdentificationError
        One line naming the field: an unknown input, no feature, a malformed expression.
    """
    if value is None or isinstance(value, ScheduleSpec):
        spec = value
    elif isinstance(value, Mapping):
        unknown = sorted(set(value) - {"inputs", "features", "max_delay"})
        if unknown:
            raise IdentificationError(f"delay_schedule: unknown field(s) {unknown}; expected "
                                      "'inputs', 'features', 'max_delay'")
        inputs = value.get("inputs", "all")
        inputs = tuple(input_names) if inputs == "all" else inputs
        if isinstance(inputs, str) or not isinstance(inputs, Sequence):
            raise IdentificationError(f"delay_schedule.inputs must be a list of inputs or "
                                      f"'all'; got {inputs!r}")
        feats = value.get("features")
        if isinstance(feats, str):
            feats = [feats]
        if not isinstance(feats, Sequence) or not feats:
            raise IdentificationError("delay_schedule.features must be a non-empty list of "
                                      f"expressions; got {feats!r}")
        md = value.get("max_delay", DEFAULT_SCHEDULE_MAX)
        if isinstance(md, bool) or not isinstance(md, (int, float)) or not md > 0:
            raise IdentificationError(f"delay_schedule.max_delay must be a positive number; "
                                      f"got {md!r}")
        spec = ScheduleSpec(inputs=tuple(str(i) for i in inputs),
                            features=tuple(str(f) for f in feats), max_delay=float(md))
    else:
        raise IdentificationError(f"delay_schedule must be a mapping with 'inputs' and "
                                  f"'features'; got {type(value).__name__}")
    if spec is None:
        return None
    unknown = [c for c in spec.inputs if c not in input_names]
    if unknown:
        raise IdentificationError(f"delay_schedule.inputs: {unknown} are not among the inputs "
                                  f"{list(input_names)}")
    for f in spec.features:
        try:
            parse_expression(f, tuple(input_names), what="feature")
        except IdentificationError as exc:
            raise IdentificationError(f"delay_schedule.features: {exc}") from None
    return spec


@dataclass(frozen=True, kw_only=True, eq=False)
class ScheduleEstimate:
    """The fitted schedule and its evidence; immutable.

    Attributes
    ----------
    schedule : DelaySchedule
    standard_errors : (k,) ndarray
        From the observed information of the profile likelihood.
    covariance : (k, k) ndarray
    loglik : float
        ``l(c_hat)``.
    lr_statistic, lr_df, lr_pvalue : float, int, float
        The test of the schedule against a constant delay (``c = 0``).
    window : int
        Lags ``W`` of the scheduled channels in the NARX.
    n_samples : int
        Rows of the regression.
    row_step : int
        Every ``row_step``-th row was used (``max_rows``).
    n_evaluations : int
        Likelihood evaluations spent.
    delay_range : (2,) tuple of float
        The least and largest ``v(t)`` over the data (samples).
    """

    schedule: DelaySchedule
    standard_errors: np.ndarray
    covariance: np.ndarray
    loglik: float
    lr_statistic: float
    lr_df: int
    lr_pvalue: float
    window: int
    n_samples: int
    row_step: int
    n_evaluations: int
    delay_range: tuple[float, float]
    info: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (what the model's ``info['delay_schedule']`` keeps)."""
        return {"coefficients": list(self.schedule.coefficients),
                "features": [f.name for f in self.schedule.features],
                "standard_errors": self.standard_errors.tolist(),
                "loglik": self.loglik, "lr_statistic": self.lr_statistic,
                "lr_df": self.lr_df, "lr_pvalue": self.lr_pvalue, "window": self.window,
                "n_samples": self.n_samples, "row_step": self.row_step,
                "n_evaluations": self.n_evaluations,
                "delay_range": list(self.delay_range)}


class _Profile:
    """``-2 l(c)`` of the scheduled NARX, on fixed rows ``t0, t0 + step, ...``.

    The regressors that do not move with ``c`` (constant, AR lags, the other channels' lags)
    are formed once with their cross products; each evaluation reads the scheduled channels at
    the rows' lags ``1..W`` behind ``v_c`` (a gather at exactly those positions) and solves the
    normal equations (Cholesky).
    """

    def __init__(self, y: np.ndarray, u: np.ndarray, sched: Sequence[int], feats: np.ndarray,
                 na: int, window: int, v_max: float, step: int) -> None:
        n, p = y.shape
        self.sched = list(sched)
        self.feats = feats
        self.window = window
        self.v_max = v_max
        t0 = max(na, window + 1 + int(math.floor(v_max)) + 1)
        rows = np.arange(t0, n, step)
        self.rows = rows.size
        us = (u - u.mean(axis=0)) / u.std(axis=0)
        self.us_sched = np.ascontiguousarray(us[:, self.sched])
        fixed = [np.ones((self.rows, 1))]
        fixed += [y[rows - i] for i in range(1, na + 1)]
        other = [j for j in range(u.shape[1]) if j not in set(self.sched)]
        fixed += [us[rows - k][:, other] for k in range(1, window + 1)]
        self.fixed = np.hstack(fixed)
        self.yt = np.ascontiguousarray(y[rows])
        self.ff = self.fixed.T @ self.fixed
        self.fy = self.fixed.T @ self.yt
        self.yy = self.yt.T @ self.yt
        # the positions s = t - k of every row's lag k, (rows, W)
        self.pos = rows[:, None] - np.arange(1, window + 1)[None, :]
        self.n_regressors = self.fixed.shape[1] + len(self.sched) * window
        self.n_eval = 0
        self._memo: dict[tuple[float, ...], float] = {}

    def columns(self, c: np.ndarray) -> np.ndarray:
        """The scheduled channels at lags ``1..W`` behind ``v_c``, ``(rows, W s)``, lag major:
        ``u_j(s - v(s))`` read between samples at ``s = t - k`` (as
        :func:`~identification._schedule.fractional_delay`; every read lies after the start)."""
        v = delay_form(self.feats, c, self.v_max)[self.pos]
        i = np.floor(v)
        f = (v - i)[:, :, None]
        p0 = self.pos - i.astype(np.int64)
        x = (1.0 - f) * self.us_sched[p0] + f * self.us_sched[p0 - 1]
        return x.reshape(self.rows, -1)

    def __call__(self, c: np.ndarray) -> float:
        key = tuple(np.asarray(c, dtype=float).tolist())
        if key not in self._memo:
            self._memo[key] = self._evaluate(np.asarray(c, dtype=float))
        return self._memo[key]

    def _evaluate(self, c: np.ndarray) -> float:
        self.n_eval += 1
        x = self.columns(c)
        kf = self.ff.shape[0]
        gram = np.empty((self.n_regressors, self.n_regressors))
        gram[:kf, :kf] = self.ff
        fx = self.fixed.T @ x
        gram[:kf, kf:] = fx
        gram[kf:, :kf] = fx.T
        gram[kf:, kf:] = x.T @ x
        xy = np.vstack([self.fy, x.T @ self.yt])
        try:
            coef = linalg.cho_solve(linalg.cho_factor(gram), xy)
        except linalg.LinAlgError:
            coef = np.linalg.lstsq(gram, xy, rcond=None)[0]
        s = (self.yy - xy.T @ coef) / self.rows
        sign, ld = np.linalg.slogdet(0.5 * (s + s.T))
        return self.rows * ld if sign > 0 else math.inf


#: Most rows of the NARX regression the likelihood is evaluated on (evenly spaced).
DEFAULT_MAX_ROWS = 30_000


def estimate_schedule(y: np.ndarray, u: np.ndarray, input_names: Sequence[str],
                      spec: ScheduleSpec, *, narx_lags: int = 8,
                      window: int | None = None,
                      max_rows: int | None = DEFAULT_MAX_ROWS) -> ScheduleEstimate:
    """Maximum-likelihood coefficients of a delay schedule (module docstring).

    Parameters
    ----------
    y : (n_samples, p) ndarray
        Outputs (centred or not: the regression has a constant).
    u : (n_samples, n_channels) ndarray
        Raw input channels in the order of ``input_names``.
    input_names : sequence of str
    spec : ScheduleSpec
    narx_lags : int
        AR lags ``na`` of the NARX.
    window : int, optional
        Lags ``W`` of every channel (default ``narx_lags``).
    max_rows : int or None
        Most rows of the regression: longer records use every ``step``-th row (``step =
        ceil(rows / max_rows)``; each row still reads the full-rate channels).  The conditional
        likelihood of a subset of rows is still maximised at the true coefficients, and the
        standard errors are those of the rows used (at the engine's 117k samples, step 4:
        about 0.4 % of the coefficients, 0.1 sample of delay), for a quarter
        of the time.  None: every row.

    Returns
    -------
    ScheduleEstimate
        ``schedule.max_delay`` is ``min(spec.max_delay, ceil(1.5 max v))`` over the data, so a
        model read beyond the identification data's operating range extrapolates the linear form
        half as far again before clipping.

    Raises
    ------
    DataError
        A feature not finite or constant, too few samples.
    """
    names = tuple(input_names)
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    w = int(narx_lags if window is None else window)
    if w < 1:
        raise IdentificationError(f"schedule window must be >= 1; got {w}")
    probe = DelaySchedule(inputs=spec.inputs,
                          features=tuple(parse_expression(f, names, what="feature")
                                        for f in spec.features),
                          coefficients=(0.0,) * len(spec.features), max_delay=spec.max_delay)
    feats = probe.feature_values(u, names)
    k = feats.shape[1]
    spread = feats.std(axis=0)
    flat = [probe.features[i].name for i in range(k) if not spread[i] > 1e-12 * max(
        1.0, abs(feats[:, i].mean()))]
    if flat:
        raise DataError(f"delay schedule: feature(s) {flat} are constant over the data (a "
                        "constant delay is the delay tests' business)")
    sched = [names.index(c) for c in spec.inputs]
    t0 = max(narx_lags, w + 1 + int(math.floor(spec.max_delay)) + 1)
    step = 1 if max_rows is None else max(1, math.ceil((y.shape[0] - t0) / int(max_rows)))
    prof = _Profile(y, u, sched, feats, narx_lags, w, spec.max_delay, step)
    if prof.rows < 4 * prof.n_regressors:
        raise DataError(f"delay schedule: {prof.rows} rows for {prof.n_regressors} "
                        "regressors; too few samples")
    # grid: each feature alone spanning 0 .. max_delay at its largest value
    fmax = np.maximum(np.abs(feats).max(axis=0), 1e-300)
    top = spec.max_delay / fmax
    best_c, best = np.zeros(k), prof(np.zeros(k))
    null = best
    levels = np.linspace(0.0, 1.0, 13 if k == 1 else 7)[1:]
    for i in range(k):
        for lev in levels:
            c = np.zeros(k)
            c[i] = lev * top[i]
            val = prof(c)
            if val < best:
                best_c, best = c, val
    res = optimize.minimize(prof, best_c, method="Nelder-Mead",
                            options={"xatol": 1e-4 * float(np.max(top)), "fatol": 0.02,
                                     "initial_simplex": _simplex(best_c, top / 12.0)})
    c_hat = np.asarray(res.x, dtype=float) if res.fun < best else best_c
    val = min(float(res.fun), best)
    cov = _observed_covariance(prof, c_hat, val, top)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    v = delay_form(feats, c_hat, spec.max_delay)
    v_cap = float(min(spec.max_delay, max(1.0, math.ceil(1.5 * float(v.max())))))
    lr = max(null - val, 0.0)
    pvalue = float(stats.chi2.sf(lr, k))
    if k == 1 and (feats.min() >= 0.0 or feats.max() <= 0.0):
        # c = 0 is on the boundary: every c of the other sign clips to v = 0, the same
        # likelihood, so LR ~ 0.5 chi2(0) + 0.5 chi2(1) under the constant delay (Self & Liang
        # 1987); with more features the chi2(k) p-value is conservative
        pvalue = 0.5 * pvalue if lr > 0.0 else 1.0
    schedule = DelaySchedule(inputs=spec.inputs, features=probe.features,
                             coefficients=tuple(c_hat.tolist()), max_delay=v_cap)
    return ScheduleEstimate(schedule=schedule, standard_errors=se, covariance=cov,
                            loglik=-0.5 * val, lr_statistic=float(lr), lr_df=k,
                            lr_pvalue=pvalue, window=w,
                            n_samples=prof.rows, row_step=step, n_evaluations=prof.n_eval,
                            delay_range=(float(v.min()), float(v.max())))


def _simplex(c: np.ndarray, step: np.ndarray) -> np.ndarray:
    out = np.tile(c, (c.size + 1, 1))
    for i in range(c.size):
        out[i + 1, i] += step[i]
    return out


def _observed_covariance(prof: _Profile, c: np.ndarray, f0: float,
                         top: np.ndarray) -> np.ndarray:
    """``(-d^2 l / dc^2)^-1 = 2 (d^2 (-2 l) / dc^2)^-1`` by central differences.

    The step of each coefficient is tuned so that ``-2 l`` rises by about 4 (two standard
    errors): the likelihood is piecewise smooth (the interpolation's kinks as ``v(t)`` crosses
    whole samples), and a step of that size averages over them.
    """
    k = c.size
    h = top * 1e-3
    for _ in range(3):
        d2 = np.array([(prof(c + _e(k, i, h[i])) + prof(c - _e(k, i, h[i])) - 2 * f0)
                       for i in range(k)])
        curv = np.where(d2 > 1e-9, d2 / h ** 2, np.nan)
        new = np.where(np.isfinite(curv), np.sqrt(8.0 / np.where(np.isfinite(curv), curv, 1.0)),
                       h * 10)
        if np.all(np.abs(np.log(new / h)) < 0.3):
            h = new
            break
        h = new
    hess = np.empty((k, k))
    for i in range(k):
        hess[i, i] = (prof(c + _e(k, i, h[i])) + prof(c - _e(k, i, h[i])) - 2 * f0) / h[i] ** 2
        for j in range(i):
            hi, hj = _e(k, i, h[i]), _e(k, j, h[j])
            hess[i, j] = hess[j, i] = (prof(c + hi + hj) - prof(c + hi - hj) - prof(c - hi + hj)
                                       + prof(c - hi - hj)) / (4 * h[i] * h[j])
    try:
        cov = 2.0 * np.linalg.inv(hess)
    except np.linalg.LinAlgError:
        cov = np.full((k, k), np.nan)
    return 0.5 * (cov + cov.T)


def _e(k: int, i: int, h: float) -> np.ndarray:
    out = np.zeros(k)
    out[i] = h
    return out
