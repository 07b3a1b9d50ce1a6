"""The state-space innovations model with delay blocks at the inputs (§II-III).

    x(t+1) = Phi x(t) + G w(t) + K nu(t)
    y(t)   = H x(t) + A w(t) + nu(t) + y_offset,     nu ~ N(0, R)

where ``w(t)`` are the model inputs: the basis terms of the raw input
channels, standardised (``(term - term_offset) / term_scale``) and delayed,
``w_j(t) = z_j(t - d_j)``; with a delay schedule, a term that reads a
scheduled input is read a further ``v(s)`` samples back, between samples
(``w_j(t) = z_j(s - v(s))``, ``s = t - d_j``; :mod:`identification._schedule`).  The model applies basis, scaling and delays
itself, so every method takes the raw channels.  The one-step predictor is
the steady-state Kalman filter in innovations form,

    x(t+1) = (Phi - K H) x(t) + (G - K A) w(t) + K (y(t) - y_offset),
    nu(t)  = y(t) - y_offset - H x(t) - A w(t),

linear and time-invariant, run in compiled code by :func:`lti_states`.

This module is the contract between the ``identification`` package (which
produces models) and the ``monitoring`` package (which scores data with them).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._basis import Basis, MonomialTerm
from ._errors import DataError, IdentificationError, ModelFileError
from ._filter import lti_states, markov_parameters
from ._schedule import DelaySchedule, fractional_delay, scheduled_terms

__all__ = ["InnovationsModel", "MODEL_FORMAT", "MODEL_VERSION"]

MODEL_FORMAT = "enginebench.innovations-model"
#: The version written for a model without a delay schedule (readers since the first take it).
MODEL_VERSION = 1
#: The version written for a model with a delay schedule: a reader that knows only version 1
#: refuses it instead of running it with constant delays.
MODEL_VERSION_SCHEDULED = 2


def _as_matrix(name: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.ndim == 1 and shape[0] == 1 and arr.shape[0] == shape[1]:
        arr = arr.reshape(shape)
    if arr.shape != shape:
        raise IdentificationError(f"{name} must have shape {shape}; got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise IdentificationError(f"{name} contains NaN or inf")
    arr.setflags(write=False)
    return arr


def _as_vector(name: str, value: Any, length: int) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (length,):
        raise IdentificationError(f"{name} must have length {length}; got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise IdentificationError(f"{name} contains NaN or inf")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, kw_only=True, eq=False)
class InnovationsModel:
    """An identified innovations model; immutable.

    Attributes
    ----------
    Phi : (n, n) ndarray
        State transition.
    G : (n, m) ndarray
        Input matrix (m = number of basis terms).
    H : (p, n) ndarray
        Output matrix.
    A : (p, m) ndarray
        Direct feed-through of the (delayed) inputs; zero columns for inputs
        that keep a delay of at least one sample.
    K : (n, p) ndarray
        Steady-state Kalman gain of the innovations form.
    R : (p, p) ndarray
        Innovation covariance (symmetric positive definite).
    output_names : tuple of str
        The outputs, in the column order of ``y``.
    basis : Basis
        Raw input channels and the terms built from them.
    input_delays : tuple of int
        Delay in samples applied to each term (length m).
    term_offset, term_scale : (m,) ndarray
        Standardisation of the terms before the delay.
    output_offset : (p,) ndarray
        Mean of the outputs removed before the state-space part.
    sample_time : float
        Seconds between samples (1.0 when unknown).
    info : dict
        Free provenance (AIC curve, past lag, selection details); saved with
        the model, never used for computation.
    delay_schedule : DelaySchedule or None
        The variable part ``v(t)`` of the delay of the terms that read a
        scheduled input (:mod:`identification._schedule`): such a term is read
        at ``t - input_delays[j] - v(t)``, between samples.
    """

    Phi: np.ndarray
    G: np.ndarray
    H: np.ndarray
    A: np.ndarray
    K: np.ndarray
    R: np.ndarray
    output_names: tuple[str, ...]
    basis: Basis
    input_delays: tuple[int, ...]
    term_offset: np.ndarray
    term_scale: np.ndarray
    output_offset: np.ndarray
    sample_time: float = 1.0
    info: Mapping[str, Any] = field(default_factory=dict)
    delay_schedule: DelaySchedule | None = None

    def __post_init__(self) -> None:
        phi = np.asarray(self.Phi, dtype=float)
        if phi.ndim != 2 or phi.shape[0] != phi.shape[1]:
            raise IdentificationError(f"Phi must be square; got shape {phi.shape}")
        n = phi.shape[0]
        p = len(self.output_names)
        m = self.basis.n_terms
        if p < 1:
            raise IdentificationError("output_names must name at least one output")
        set_ = object.__setattr__
        set_(self, "output_names", tuple(str(s) for s in self.output_names))
        set_(self, "Phi", _as_matrix("Phi", phi, (n, n)))
        set_(self, "G", _as_matrix("G", self.G, (n, m)))
        set_(self, "H", _as_matrix("H", self.H, (p, n)))
        set_(self, "A", _as_matrix("A", self.A, (p, m)))
        set_(self, "K", _as_matrix("K", self.K, (n, p)))
        set_(self, "R", _as_matrix("R", self.R, (p, p)))
        if not np.allclose(self.R, self.R.T, rtol=1e-10, atol=0.0):
            raise IdentificationError("R must be symmetric")
        if np.any(np.linalg.eigvalsh(self.R) <= 0):
            raise IdentificationError("R must be positive definite")
        delays = tuple(int(d) for d in self.input_delays)
        if len(delays) != m or any(d < 0 for d in delays):
            raise IdentificationError(
                f"input_delays must be {m} non-negative integers; got {list(self.input_delays)}")
        set_(self, "input_delays", delays)
        set_(self, "term_offset", _as_vector("term_offset", self.term_offset, m))
        set_(self, "term_scale", _as_vector("term_scale", self.term_scale, m))
        if np.any(self.term_scale <= 0):
            raise IdentificationError("term_scale must be positive")
        set_(self, "output_offset", _as_vector("output_offset", self.output_offset, p))
        if not (math.isfinite(self.sample_time) and self.sample_time > 0):
            raise IdentificationError(f"sample_time must be positive; got {self.sample_time}")
        set_(self, "info", dict(self.info))
        sch = self.delay_schedule
        if sch is not None:
            if not isinstance(sch, DelaySchedule):
                raise IdentificationError(
                    f"delay_schedule must be a DelaySchedule; got {type(sch).__name__}")
            unknown = [c for c in (*sch.inputs, *sch.channels) if c not in self.input_channels]
            if unknown:
                raise IdentificationError(
                    f"delay_schedule reads channel(s) {sorted(set(unknown))} that are not among "
                    f"the input channels {list(self.input_channels)}")

    # ------------------------------------------------------------ dimensions
    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]

    @property
    def n_outputs(self) -> int:
        return self.H.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of model inputs (basis terms)."""
        return self.G.shape[1]

    @property
    def input_channels(self) -> tuple[str, ...]:
        """The raw input channels the model reads."""
        return self.basis.channels

    @property
    def scheduled_terms(self) -> tuple[int, ...]:
        """Indices of the terms behind a scheduled (variable) delay; empty without a schedule."""
        return scheduled_terms(self.basis, self.delay_schedule)

    @property
    def max_delay(self) -> int:
        """The most samples any term is read back: its fixed block, plus
        ``floor(v_max) + 1`` for a scheduled term."""
        reach = self.delay_schedule.reach if self.delay_schedule is not None else 0
        sched = set(self.scheduled_terms)
        return max((d + (reach if j in sched else 0) for j, d in enumerate(self.input_delays)),
                   default=0)

    def variable_delay(self, u: np.ndarray) -> np.ndarray | None:
        """The schedule's ``v(t)`` on raw channels ``u`` (samples), or None without one.

        Parameters
        ----------
        u : (n_samples, n_channels) ndarray

        Returns
        -------
        (n_samples,) ndarray or None
        """
        if self.delay_schedule is None:
            return None
        return self.delay_schedule.variable_delay(np.asarray(u, dtype=float),
                                                  self.input_channels)

    # ------------------------------------------------------------------ data
    def check_data(self, y: np.ndarray | None, u: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
        """Validate ``y`` (n, p) and raw ``u`` (n, n_channels); return float arrays."""
        u = np.asarray(u, dtype=float)
        nc = len(self.input_channels)
        if u.ndim != 2 or u.shape[1] != nc:
            raise DataError(
                f"u must have shape (n_samples, {nc}) for input channels "
                f"{list(self.input_channels)}; got {u.shape}")
        if not np.all(np.isfinite(u)):
            bad = [self.input_channels[j] for j in range(nc) if not np.all(np.isfinite(u[:, j]))]
            raise DataError(f"input data contain NaN or inf in channel(s) {bad}")
        if y is not None:
            y = np.asarray(y, dtype=float)
            if y.ndim == 1 and self.n_outputs == 1:
                y = y[:, None]
            if y.ndim != 2 or y.shape[1] != self.n_outputs:
                raise DataError(
                    f"y must have shape (n_samples, {self.n_outputs}) for outputs "
                    f"{list(self.output_names)}; got {y.shape}")
            if y.shape[0] != u.shape[0]:
                raise DataError(f"y has {y.shape[0]} samples but u has {u.shape[0]}")
            if not np.all(np.isfinite(y)):
                bad = [self.output_names[i] for i in range(self.n_outputs)
                       if not np.all(np.isfinite(y[:, i]))]
                raise DataError(f"output data contain NaN or inf in channel(s) {bad}")
        return y, u

    def scale_terms(self, terms: np.ndarray) -> np.ndarray:
        """Standardise basis-term values: ``(terms - term_offset) / term_scale``."""
        return (terms - self.term_offset) / self.term_scale

    def delay(self, z: np.ndarray, terms: Sequence[int] | None = None, *,
              u: np.ndarray | None = None) -> np.ndarray:
        """Apply the input delay blocks: ``w_j(t) = z_j(t - d_j)``, zero before the start.

        Parameters
        ----------
        z : (n_samples, ..., k) array_like
            Standardised terms, or their derivatives (any axes between time and
            terms); the last axis holds the terms.
        terms : sequence of int, optional
            The indices of the terms on the last axis of ``z`` (``k`` of them);
            all ``m`` terms in order by default.
        u : (n_samples, n_channels) array_like, optional
            The raw channels, needed when a term of ``terms`` is scheduled: it is
            read at ``t - d_j - v(t)`` (:mod:`identification._schedule`).

        Returns
        -------
        (n_samples, ..., k) ndarray
        """
        z = np.asarray(z, dtype=float)
        idx = range(self.n_inputs) if terms is None else terms
        if z.ndim < 2 or z.shape[-1] != len(idx):
            raise DataError(f"z must have shape (n_samples, ..., {len(idx)}) (one column per "
                            f"term); got {z.shape}")
        w = np.zeros_like(z)
        n = z.shape[0]
        sched = set(self.scheduled_terms)
        v = None
        if sched.intersection(idx):
            if u is None:
                raise DataError("the model has a delay schedule: delay() needs the raw "
                                "channels u to read the scheduled terms")
            v = self.variable_delay(u)
            if v.shape[0] != n:
                raise DataError(f"u has {v.shape[0]} samples but z has {n}")
        for k, j in enumerate(idx):
            d = self.input_delays[j]
            if j in sched:
                w[..., k] = fractional_delay(z[..., k], d, v)
            elif d < n:
                w[d:, ..., k] = z[: n - d, ..., k]
        return w

    def model_inputs(self, u: np.ndarray, *, checked: bool = False) -> np.ndarray:
        """The model inputs ``w(t)`` from raw channels ``u`` (basis, scaling, delays).

        Parameters
        ----------
        u : (n_samples, n_channels) array_like
        checked : bool
            ``u`` is already a float array that passed :meth:`check_data`.

        Returns
        -------
        (n_samples, m) ndarray
            ``w_j(t) = (term_j(t - d_j) - term_offset_j) / term_scale_j``, zero for
            ``t < d_j``; the transpose of a channel-first buffer (each term's
            samples contiguous).

        Notes
        -----
        Built term by term into the channel-first buffer (contiguous reads and
        writes, the delay folded into where each term is written).  Monomial
        terms are formed here by repeated multiplication (the values of
        :meth:`Basis.evaluate` to rounding); other terms through the basis.  A
        scheduled term is read at ``s - v(s)``, ``s = t - d_j``, between samples
        (:func:`~identification._schedule.fractional_delay`).
        """
        if not checked:
            _, u = self.check_data(None, u)
        sched = self.scheduled_terms
        wt = self._fixed_inputs(u, skip=frozenset(sched))
        if sched:
            v = self.variable_delay(u)
            vals = self.basis.select(list(sched)).evaluate(u)
            for k, j in enumerate(sched):
                zj = (vals[:, k] - self.term_offset[j]) / self.term_scale[j]
                wt[j] = fractional_delay(zj, self.input_delays[j], v)
        return wt.T

    def _fixed_inputs(self, u: np.ndarray, skip: frozenset[int] = frozenset()) -> np.ndarray:
        """The model inputs with the fixed delay blocks, channel first ``(m, n_samples)``; the
        rows of the terms in ``skip`` (the scheduled ones) are left unset."""
        n = u.shape[0]
        wt = np.empty((self.n_inputs, n))
        terms = self.basis.terms
        if all(isinstance(t, MonomialTerm) for t in terms):
            ut = np.ascontiguousarray(u.T)
            col = {c: i for i, c in enumerate(self.input_channels)}
            for j, (t, dl) in enumerate(zip(terms, self.input_delays)):
                if j in skip:
                    continue
                dl = min(dl, n)
                wt[j, :dl] = 0.0
                dst = wt[j, dl:]
                factors = [ut[col[c], :n - dl] for c, pw in t.powers for _ in range(pw)]
                if not factors:  # the constant term
                    dst[:] = 1.0 - self.term_offset[j]
                elif len(factors) == 1:
                    if self.term_offset[j] != 0.0:
                        np.subtract(factors[0], self.term_offset[j], out=dst)
                    else:
                        dst[:] = factors[0]
                else:
                    np.multiply(factors[0], factors[1], out=dst)
                    for f in factors[2:]:
                        dst *= f
                    if self.term_offset[j] != 0.0:
                        dst -= self.term_offset[j]
                if self.term_scale[j] != 1.0:
                    dst *= 1.0 / self.term_scale[j]
            return wt
        fixed = [j for j in range(self.n_inputs) if j not in skip]
        values = self.basis.select(fixed).evaluate(u) if skip else self.basis.evaluate(u)
        for k, j in enumerate(fixed):
            dl = min(self.input_delays[j], n)
            wt[j, :dl] = 0.0
            np.subtract(values[:n - dl, k], self.term_offset[j], out=wt[j, dl:])
            wt[j, dl:] /= self.term_scale[j]
        return wt

    # ------------------------------------------------------------- filtering
    def predictor_states(self, y: np.ndarray, w: np.ndarray,
                         x0: np.ndarray | None = None) -> np.ndarray:
        """One-step predicted states ``x(t|t-1)`` given model inputs ``w``.

        Parameters
        ----------
        y : (n_samples, p) ndarray
            Outputs (offset not yet removed).
        w : (n_samples, m) ndarray
            Model inputs, as returned by :meth:`model_inputs`.
        x0 : (n,) ndarray, optional
            ``x(0|-1)``; zero by default.

        Returns
        -------
        (n_samples, n) ndarray
        """
        yc = y - self.output_offset
        drive = w @ (self.G - self.K @ self.A).T + yc @ self.K.T
        return lti_states(self.Phi - self.K @ self.H, drive, x0)

    def innovations_from_inputs(self, y: np.ndarray, w: np.ndarray,
                                x0: np.ndarray | None = None) -> np.ndarray:
        """Innovations ``nu(t) = y(t) - y_hat(t|t-1)`` from model inputs ``w``.

        Returns
        -------
        (n_samples, p) ndarray
        """
        x = self.predictor_states(y, w, x0)
        return y - self.output_offset - x @ self.H.T - w @ self.A.T

    def innovations(self, y: np.ndarray, u: np.ndarray,
                    x0: np.ndarray | None = None) -> np.ndarray:
        """Innovations (one-step prediction errors) on data.

        Parameters
        ----------
        y : (n_samples, p) array_like
        u : (n_samples, n_channels) array_like
            Raw input channels.
        x0 : (n,) array_like, optional
            Initial predicted state; zero by default, so the first
            ``burn_in`` samples carry the start-up transient.

        Returns
        -------
        (n_samples, p) ndarray
        """
        y, u = self.check_data(y, u)
        return self.innovations_from_inputs(y, self.model_inputs(u), x0)

    def predict(self, y: np.ndarray, u: np.ndarray, *, horizon: int | float = 1,
                x0: np.ndarray | None = None) -> np.ndarray:
        """K-step-ahead predictions ``y_hat(t | t-K)``; ``horizon=inf`` simulates.

        Parameters
        ----------
        y : (n_samples, p) array_like
            Measured outputs (ignored for ``horizon=inf``).
        u : (n_samples, n_channels) array_like
        horizon : int >= 1 or math.inf
        x0 : (n,) array_like, optional

        Returns
        -------
        (n_samples, p) ndarray
            Row t predicts y(t) from outputs up to t - horizon and all inputs up
            to t.  The first ``horizon - 1`` rows (no data yet) hold the
            simulation from ``x0``; so a horizon of at least ``n_samples``
            gives the simulation (``horizon=inf``) on every row.

        Notes
        -----
        With ``s(t)`` the noise-free simulation and ``x(t)`` the one-step
        predictor, ``x(t+k|t) - s(t+k) = Phi^(k-1) (x(t+1) - s(t+1))``
        because between t+1 and t+k no innovation corrects the state; hence
        ``y_hat(t+k|t) = H s(t+k) + A w(t+k) + H Phi^(k-1) (x(t+1) - s(t+1))``.
        """
        y_arr, u = self.check_data(None if horizon == math.inf else y, u)
        w = self.model_inputs(u)
        sim = lti_states(self.Phi, w @ self.G.T, x0)
        base = sim @ self.H.T + w @ self.A.T + self.output_offset
        if horizon == math.inf:
            return base
        if not (isinstance(horizon, (int, np.integer)) and not isinstance(horizon, bool)
                and horizon >= 1):
            raise IdentificationError(f"horizon must be an integer >= 1 or inf; got {horizon!r}")
        y_arr, _ = self.check_data(y, u)
        k, n = int(horizon), w.shape[0]
        if k >= n:
            # Row t corrects by the state difference of row t - k + 1; for k >= n that is at most
            # row 0 (k = n), where the predictor and the simulation both start from x0.
            return base
        x = self.predictor_states(y_arr, w, x0)
        gain = self.H @ np.linalg.matrix_power(self.Phi, k - 1)
        out = base.copy()
        out[k - 1:] += (x - sim)[: n - k + 1] @ gain.T
        return out

    def fit_initial_state(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The initial state whose simulation (``horizon=inf``) fits the outputs best.

        ``x0 = argmin sum_t |W (y(t) - y_s(t; x0))|^2`` with ``y_s`` the noise-free
        simulation from ``x(0) = x0`` and ``W = diag(1 / std(y_i))`` (each output by its
        spread, as the fit percentages score it).  ``y_s`` is affine in ``x0``
        (``y_s(t; x0) = y_s(t; 0) + H Phi^t x0``), so this is one least-squares problem: the
        estimated initial condition of MATLAB's ``compare``, where a zero state would score
        the start-up transient of a record that does not start at rest.

        Parameters
        ----------
        y : (n_samples, p) array_like
        u : (n_samples, n_channels) array_like

        Returns
        -------
        (n,) ndarray
            For ``predict(y, u, horizon=inf, x0=...)``.
        """
        from ._output_error import initial_state_fit, output_weights

        y_arr, u = self.check_data(y, u)
        resid = y_arr - self.predict(y_arr, u, horizon=math.inf)
        return initial_state_fit(self.Phi, self.H, resid, output_weights(y_arr))[0]

    def simulate(self, u: np.ndarray, *, rng: None | int | np.random.Generator = None,
                 noise: bool = False, x0: np.ndarray | None = None) -> np.ndarray:
        """Outputs driven by the inputs, optionally with innovations drawn from N(0, R).

        Parameters
        ----------
        u : (n_samples, n_channels) array_like
        rng : None, int or numpy.random.Generator
            Source of the innovations when ``noise`` is true.
        noise : bool
            Add the stochastic part ``K nu`` and ``nu``.
        x0 : (n,) array_like, optional

        Returns
        -------
        (n_samples, p) ndarray
        """
        _, u = self.check_data(None, u)
        w = self.model_inputs(u)
        drive = w @ self.G.T
        out_direct = w @ self.A.T
        if noise:
            gen = np.random.default_rng(rng)
            nu = gen.standard_normal((u.shape[0], self.n_outputs)) @ np.linalg.cholesky(self.R).T
            drive = drive + nu @ self.K.T
            out_direct = out_direct + nu
        x = lti_states(self.Phi, drive, x0)
        return x @ self.H.T + out_direct + self.output_offset

    # ------------------------------------------------------- system views
    def impulse_response(self, n_lags: int, *, include_delays: bool = True) -> np.ndarray:
        """Markov parameters of the deterministic part, in raw term units.

        Parameters
        ----------
        n_lags : int
            Number of lags, 0..n_lags-1.
        include_delays : bool
            Shift each input's response by its delay (the response to the raw
            term); otherwise the response to the delayed input ``w``.

        Returns
        -------
        (n_lags, p, m) ndarray
            ``h[k]`` = response at lag k: ``A`` at k = d, ``H Phi^(k-d-1) G``
            after, divided by ``term_scale`` so it maps raw term units to output.
            A scheduled term's response is shifted by its fixed block only (its
            variable part depends on the operating point).
        """
        base = markov_parameters(self.Phi, self.G, self.H, self.A, n_lags) / self.term_scale
        return self.delay(base) if include_delays else base

    def to_statespace(self, *, include_noise: bool = True):
        """A python-control ``StateSpace`` view (discrete time, ``dt = sample_time``).

        With ``include_noise`` the inputs are ``[w; nu]`` and the matrices
        ``(Phi, [G K], H, [A I])``; otherwise ``(Phi, G, H, A)``.  The inputs
        are the delayed, standardised terms ``w``, not the raw channels.
        """
        import control

        if include_noise:
            b = np.hstack([self.G, self.K])
            d = np.hstack([self.A, np.eye(self.n_outputs)])
        else:
            b, d = self.G, self.A
        names_in = [f"w[{n}]" for n in self.basis.names]
        if include_noise:
            names_in += [f"nu[{n}]" for n in self.output_names]
        return control.ss(np.array(self.Phi), np.array(b), np.array(self.H), np.array(d),
                          self.sample_time, inputs=names_in, outputs=list(self.output_names))

    # ------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary; floats are written exactly (Python's repr)."""
        out = {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION if self.delay_schedule is None else MODEL_VERSION_SCHEDULED,
            "output_names": list(self.output_names),
            "basis": self.basis.to_dict(),
            "input_delays": list(self.input_delays),
            "term_offset": self.term_offset.tolist(),
            "term_scale": self.term_scale.tolist(),
            "output_offset": self.output_offset.tolist(),
            "sample_time": self.sample_time,
            "Phi": self.Phi.tolist(), "G": self.G.tolist(), "H": self.H.tolist(),
            "A": self.A.tolist(), "K": self.K.tolist(), "R": self.R.tolist(),
            "info": _jsonable(self.info),
        }
        if self.delay_schedule is not None:
            out["delay_schedule"] = self.delay_schedule.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "model") -> InnovationsModel:
        """Inverse of :meth:`to_dict`; errors name the source and the field."""
        if not isinstance(data, Mapping):
            raise ModelFileError(f"{source}: expected a JSON object; got {type(data).__name__}")
        if data.get("format") != MODEL_FORMAT:
            raise ModelFileError(
                f"{source}: field 'format' must be '{MODEL_FORMAT}'; got {data.get('format')!r}")
        version = data.get("version")
        if version not in (MODEL_VERSION, MODEL_VERSION_SCHEDULED) or isinstance(version, bool):
            raise ModelFileError(
                f"{source}: field 'version' must be {MODEL_VERSION} or "
                f"{MODEL_VERSION_SCHEDULED}; got {version!r}")
        if (version == MODEL_VERSION_SCHEDULED) != ("delay_schedule" in data):
            raise ModelFileError(
                f"{source}: a version-{MODEL_VERSION_SCHEDULED} model has a 'delay_schedule' "
                f"and a version-{MODEL_VERSION} model none; got version {version} "
                f"{'with' if 'delay_schedule' in data else 'without'} one")
        required = ["output_names", "basis", "input_delays", "term_offset", "term_scale",
                    "output_offset", "sample_time", "Phi", "G", "H", "A", "K", "R"]
        missing = [k for k in required if k not in data]
        if missing:
            raise ModelFileError(f"{source}: missing field(s) {missing}")
        try:
            n = len(data["Phi"])
            basis = Basis.from_dict(data["basis"])
            schedule = (DelaySchedule.from_dict(data["delay_schedule"], basis.channels)
                        if "delay_schedule" in data else None)
            return cls(
                Phi=np.array(data["Phi"], dtype=float).reshape(n, n) if n else np.zeros((0, 0)),
                G=np.array(data["G"], dtype=float).reshape(n, -1) if n else
                np.zeros((0, len(data["input_delays"]))),
                H=np.array(data["H"], dtype=float).reshape(len(data["output_names"]), n),
                A=np.array(data["A"], dtype=float), K=np.array(data["K"], dtype=float).reshape(
                    n, len(data["output_names"])),
                R=np.array(data["R"], dtype=float),
                output_names=tuple(data["output_names"]),
                basis=basis, delay_schedule=schedule,
                input_delays=tuple(data["input_delays"]),
                term_offset=np.array(data["term_offset"], dtype=float),
                term_scale=np.array(data["term_scale"], dtype=float),
                output_offset=np.array(data["output_offset"], dtype=float),
                sample_time=float(data["sample_time"]),
                info=dict(data.get("info", {})),
            )
        except (IdentificationError, TypeError, ValueError, KeyError) as exc:
            raise ModelFileError(f"{source}: {exc}") from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as versioned JSON, atomically (temp file, then rename).

        The file keeps the mode of the file it replaces, else gets 0666 minus the umask, as
        ``open`` would give it (and as the bench writes datasets).

        Returns
        -------
        pathlib.Path
            The written path.
        """
        path = Path(path)
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False)
        directory = path.parent if str(path.parent) else Path(".")
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
        except OSError as exc:
            raise ModelFileError(f"cannot write model file {path}: {exc.strerror}") from None
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.chmod(tmp, _file_mode(path))  # mkstemp makes 0600; give the usual mode
            os.replace(tmp, path)
        except BaseException as exc:
            if os.path.exists(tmp):
                os.unlink(tmp)
            if isinstance(exc, OSError):
                raise ModelFileError(f"cannot write model file {path}: "
                                     f"{exc.strerror or exc}") from None
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> InnovationsModel:
        """Read a model written by :meth:`save`."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ModelFileError(f"cannot read model file {path}: {exc.strerror}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ModelFileError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        return cls.from_dict(data, source=str(path))


def _file_mode(path: Path) -> int:
    """The existing file's mode, else 0666 minus the umask (what ``open`` would give).

    The same rule as the bench's dataset writer, which this package must not import.
    """
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _jsonable(obj: Any) -> Any:
    """Convert numpy values inside ``info`` to plain JSON types."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
