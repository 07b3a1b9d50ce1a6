"""Log-likelihood, efficient score and Fisher information of fault parameters (eqs. 4-8).

The model's steady-state Kalman predictor gives the innovations
``nu_t(theta)`` of the transformed data (see :mod:`monitoring._faults`); the
derivatives ``d nu / d theta_a`` and ``d2 nu / d theta_a d theta_b`` are the
*same* LTI predictor applied to the derivative inputs (the chain rule through
basis, scaling and delays), so all of them run through one modal
decomposition in compiled code (:func:`identification.lti_outputs_many`).
The model's own :meth:`~identification.InnovationsModel.model_inputs` and
:meth:`~identification.InnovationsModel.delay` give the inputs and delay the
derivatives.

Start-up: by default the predictor starts from ``x(0|-1) = 0`` and the first
``burn_in`` samples are discarded (the paper, §VI: "The first 29 points
are used for initialization"; :func:`~monitoring.startup_samples` takes more
for a predictor that forgets its start more slowly).  Alternatively an initial state covariance
``P0`` gives the exact time-varying Kalman filter from ``x(0|-1) = 0``:
``R_t = H P_t H' + R``, ``K_t = (Phi P_t H' + K R) R_t^-1``,
``P_{t+1} = Phi P_t Phi' + K R K' - K_t R_t K_t'`` (state noise ``K nu``,
correlated with the measurement noise ``nu``), run until ``P_t`` has
converged to the steady state (``P = 0``, ``K_t = K``, ``R_t = R``) and
steady-state after.  In both cases innovation and covariance are the prior
(one-step predictor) ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from identification import (Basis, IdentificationError, InnovationsModel, MonomialTerm,
                            lti_outputs_many)

from ._errors import MonitoringError
from ._faults import Fault, check_model_faults
from ._startup import startup_samples

__all__ = ["FaultModel", "Evaluation"]

_P_CONVERGED = 1e-13


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Evaluation:
    """Whitened innovations and their theta-derivatives at one parameter value.

    Attributes
    ----------
    e : (n_samples, p) ndarray
        Whitened innovations ``e_t = L_t^-1 nu_t`` (``R_t = L_t L_t'``).
    de : (n_samples, d, p) ndarray
        ``d e_t / d theta_a``.
    d2e : (n_samples, d, d, p) ndarray or None
        ``d2 e_t / d theta_a d theta_b`` (when second derivatives were asked for).
    logdet : (n_samples,) ndarray
        ``ln |R_t|``.
    used : (n_samples,) bool ndarray
        Samples that enter the likelihood (after the burn-in).
    nu : (n_samples, p) ndarray
        Innovations (not whitened).
    """

    e: np.ndarray
    de: np.ndarray
    d2e: np.ndarray | None
    logdet: np.ndarray
    used: np.ndarray
    nu: np.ndarray

    def score_obs(self) -> np.ndarray:
        """Per-sample scores ``s_t = -de_t' e_t``, shape (n_samples, d); zero in the burn-in."""
        if self.e.shape[1] == 1:
            s = self.de[:, :, 0] * -self.e
        else:
            s = -np.einsum("tap,tp->ta", self.de, self.e)
        s[:_n_unused(self.used)] = 0.0
        return s

    def information_obs(self, kind: str = "expected") -> np.ndarray:
        """Per-sample information, shape (n_samples, d, d); zero in the burn-in.

        ``kind='expected'``: ``I_t = de_t' de_t``; ``kind='observed'``:
        ``J_t = de_t' de_t + sum_k e_tk d2e_tk`` (needs ``d2e``, an evaluation with
        ``second=True``).
        """
        _check_kind(kind)
        if kind == "observed" and self.d2e is None:
            raise MonitoringError("the observed information needs the second derivatives; "
                                  "evaluate with second=True")
        if self.e.shape[1] == 1:
            g = self.de[:, :, 0]
            info = g[:, :, None] * g[:, None, :]
        else:
            info = np.einsum("tap,tbp->tab", self.de, self.de)
        if kind == "observed":
            info = info + np.einsum("tabp,tp->tab", self.d2e, self.e)
        info[:_n_unused(self.used)] = 0.0
        return info


class FaultModel:
    """The log-likelihood (eq. 4) of an innovations model as a function of fault parameters.

    Parameters
    ----------
    model : InnovationsModel
        The baseline (no-fault) model.
    faults : sequence of Fault
        The ``d`` fault parameters, in order.
    burn_in : int, optional
        Samples at the start excluded from every sum; default
        :func:`~monitoring.startup_samples` of the model (at least the
        paper's 29) with the steady-state start-up, 0 with
        ``initial_covariance``.
    initial_covariance : (n, n) array_like, optional
        ``P0`` of ``x(0|-1) = 0`` for the time-varying start-up.

    Notes
    -----
    With whitened innovations ``e_t`` and ``R_t = L_t L_t'``:

    * ``l(theta) = -1/2 sum_t [p ln(2 pi) + ln|R_t| + e_t' e_t]`` (eq. 4);
    * ``s_t = -de_t' e_t`` (per-sample score), ``U = sum_t s_t`` (eq. 6);
    * expected information ``I_t = de_t' de_t`` (eq. 7, exact for a linear
      Gaussian system: ``de`` does not depend on the noise);
    * observed information ``J_t = de_t' de_t + sum_k e_tk d2e_tk`` (eq. 8).

    Sums run over ``t >= burn_in``.
    """

    def __init__(self, model: InnovationsModel, faults: Sequence[Fault], *,
                 burn_in: int | None = None,
                 initial_covariance: np.ndarray | None = None) -> None:
        if not isinstance(model, InnovationsModel):
            raise MonitoringError(f"model must be an InnovationsModel; got {type(model).__name__}")
        self.model = model
        self.faults = check_model_faults(faults, model)
        if initial_covariance is not None:
            p0 = np.asarray(initial_covariance, dtype=float)
            n = model.n_states
            if p0.shape != (n, n):
                raise MonitoringError(
                    f"initial_covariance must have shape ({n}, {n}); got {p0.shape}")
            if not np.all(np.isfinite(p0)) or not np.allclose(p0, p0.T) or \
                    np.any(np.linalg.eigvalsh((p0 + p0.T) / 2) < -1e-12 * max(1.0, np.abs(p0).max())):
                raise MonitoringError("initial_covariance must be finite, symmetric and "
                                      "positive semi-definite")
            self.initial_covariance: np.ndarray | None = (p0 + p0.T) / 2
        else:
            self.initial_covariance = None
        if burn_in is None:
            burn_in = startup_samples(model) if initial_covariance is None else 0
        if int(burn_in) != burn_in or burn_in < 0:
            raise MonitoringError(f"burn_in must be a non-negative integer; got {burn_in!r}")
        self.burn_in = int(burn_in)
        self._channel = []
        for f in self.faults:
            out = f.on_output if f.on_output is not None else f.channel in model.output_names
            idx = (model.output_names.index(f.channel) if out
                   else model.input_channels.index(f.channel))
            self._channel.append((out, idx))
        # The basis terms that use a faulted input channel, and a sub-basis of them.
        fch = {f.channel for f, (out, _) in zip(self.faults, self._channel) if not out}
        self._terms = [j for j, t in enumerate(model.basis.terms) if fch & set(t.channels)]
        sub_ch = [c for c in model.input_channels
                  if any(c in model.basis.terms[j].channels for j in self._terms)]
        self._sub_basis = Basis(tuple(sub_ch), tuple(model.basis.terms[j] for j in self._terms))
        self._sub_cols = [model.input_channels.index(c) for c in sub_ch]
        self._monomial = all(isinstance(t, MonomialTerm) for t in model.basis.terms)
        self._chol = np.linalg.cholesky(model.R)
        self._linv = np.linalg.inv(self._chol)
        self._F = model.Phi - model.K @ model.H
        self._Bw = model.G - model.K @ model.A

    # ------------------------------------------------------------ helpers
    @property
    def n_params(self) -> int:
        return len(self.faults)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.faults)

    @property
    def theta0(self) -> np.ndarray:
        """The null values (0 for biases, 1 for gains), shape (d,)."""
        return np.array([f.null_value for f in self.faults])

    def check_data(self, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Validate ``y`` (n_samples, p) and raw ``u`` (n_samples, n_channels)."""
        try:
            y2, u2 = self.model.check_data(y, u)
        except IdentificationError as exc:
            raise MonitoringError(str(exc)) from None
        assert y2 is not None
        if y2.shape[0] <= self.burn_in:
            raise MonitoringError(
                f"data have {y2.shape[0]} samples, not more than burn_in = {self.burn_in}")
        return y2, u2

    def _theta(self, theta: np.ndarray | Sequence[float] | None) -> np.ndarray:
        if theta is None:
            return self.theta0
        th = np.asarray(theta, dtype=float).reshape(-1)
        if th.shape != (self.n_params,) or not np.all(np.isfinite(th)):
            raise MonitoringError(f"theta must be {self.n_params} finite numbers; got {theta!r}")
        return th

    # ------------------------------------------------------------ evaluation
    def evaluate(self, y: np.ndarray, u: np.ndarray, theta: np.ndarray | None = None, *,
                 second: bool = False, checked: bool = False) -> Evaluation:
        """Innovations and their derivatives w.r.t. theta on data.

        Parameters
        ----------
        y : (n_samples, p) array_like
        u : (n_samples, n_channels) array_like
            Raw input channels.
        theta : (d,) array_like, optional
            Where to evaluate; the null ``theta0`` by default.
        second : bool
            Also compute the second derivatives (for the observed information).

        Returns
        -------
        Evaluation
        """
        if not checked:
            y, u = self.check_data(y, u)
        th = self._theta(theta)
        m = self.model
        n_s, p = y.shape
        d = self.n_params
        ym = y.copy()
        um = u.copy()
        dy: dict[int, tuple[int, np.ndarray]] = {}
        d2y: dict[int, tuple[int, np.ndarray]] = {}
        du = np.zeros((n_s, d, len(self._sub_cols)))
        d2u = np.zeros((n_s, d, d, len(self._sub_cols))) if second else None
        for a, (f, (out, idx)) in enumerate(zip(self.faults, self._channel)):
            src = y if out else u
            val, d1, d2 = f.apply(src[:, idx], th[a])
            if f.kind == "transform":
                v0, _, _ = f.apply(src[:, idx], f.null_value)
                if not np.allclose(v0, src[:, idx], rtol=1e-12, atol=1e-12):
                    raise MonitoringError(
                        f"fault '{f.name}': func(x, null_value) must return x (the identity)")
            if out:
                ym[:, idx] = val
                dy[a] = (idx, d1)
                d2y[a] = (idx, d2)
            else:
                um[:, idx] = val
                k = self._sub_cols.index(idx)
                du[:, a, k] = d1
                if d2u is not None:
                    d2u[:, a, a, k] = d2
        if any(f.kind == "transform" for f in self.faults) and not (
                np.all(np.isfinite(ym)) and np.all(np.isfinite(um))):
            raise MonitoringError("the fault transformation produced NaN or inf")
        yc = ym - m.output_offset
        w = m.model_inputs(um, checked=True)
        # Derivatives of the (sub-basis) terms, scaled and delayed.
        jt = self._terms
        if jt:
            if second or not self._monomial:
                dT, d2T = self._sub_basis.derivatives(um[:, self._sub_cols], du, d2u)
            else:
                dT, d2T = self._monomial_derivatives(um, du), None
            scale = m.term_scale[jt]
            dT = m.delay(dT / scale, jt, u=u)
            d2T = m.delay(d2T / scale, jt, u=u) if second else None
        else:
            dT = np.zeros((n_s, d, 0))
            d2T = np.zeros((n_s, d, d, 0)) if second else None
        A_j = m.A[:, jt]
        Bw_j = self._Bw[:, jt]
        K = m.K
        # Records: nominal, first derivatives, second derivatives (a <= b).
        records: list[list[tuple[np.ndarray, np.ndarray]]] = []
        direct: list[np.ndarray] = []
        records.append([(self._Bw, w), (K, yc)])
        direct.append(yc - w @ m.A.T if np.any(m.A) else yc)
        for a in range(d):
            rec, dirc = _derivative_record(dT[:, a, :], dy.get(a), Bw_j, A_j, K, p)
            records.append(rec)
            direct.append(dirc)
        pairs = [(a, b) for a in range(d) for b in range(a, d)] if second else []
        for a, b in pairs:
            assert d2T is not None
            rec, dirc = _derivative_record(d2T[:, a, b, :], d2y.get(a) if a == b else None,
                                           Bw_j, A_j, K, p)
            records.append(rec)
            direct.append(dirc)
        nus, logdet, linv_t = self._filter(records, direct, n_s, p)
        nu = nus[0]
        if linv_t is None:
            e_all = nus * self._linv[0, 0] if p == 1 else nus @ self._linv.T
            logdet_arr = np.full(n_s, logdet)
        else:
            e_all = np.einsum("tij,ktj->kti", linv_t, nus)
            logdet_arr = logdet
        e = e_all[0]
        de = np.ascontiguousarray(e_all[1:1 + d].transpose(1, 0, 2))
        d2e = None
        if second:
            d2e = np.empty((n_s, d, d, p))
            for r, (a, b) in enumerate(pairs):
                d2e[:, a, b] = e_all[1 + d + r]
                d2e[:, b, a] = e_all[1 + d + r]
        used = np.zeros(n_s, dtype=bool)
        used[self.burn_in:] = True
        return Evaluation(e=e, de=de, d2e=d2e, logdet=logdet_arr, used=used, nu=nu)

    def _monomial_derivatives(self, um: np.ndarray, du: np.ndarray) -> np.ndarray:
        """First theta-derivatives of the sub-basis monomials, (n, d, n_sub_terms).

        ``d/dtheta_a prod_c u_c^p_c = p_c u_c^(p_c - 1) prod_(c' != c) u_c'^p_c' du_c/dtheta_a``
        for the channel c of fault a (one fault per channel).  Agrees with
        :meth:`Basis.derivatives` (tested); used when no second derivatives
        are needed because it avoids the Hessians of every term.
        """
        n, d = um.shape[0], du.shape[1]
        col = {c: i for i, c in enumerate(self.model.input_channels)}
        sub = {c: k for k, c in enumerate(self._sub_basis.channels)}
        out = np.zeros((n, d, len(self._terms)))
        for k, t in enumerate(self._sub_basis.terms):
            for a in range(d):
                for c, pw in t.powers:
                    dua = du[:, a, sub[c]]
                    if not np.any(dua):
                        continue
                    g = pw * um[:, col[c]] ** (pw - 1) if pw > 1 else np.ones(n)
                    for c2, pw2 in t.powers:
                        if c2 != c:
                            g = g * um[:, col[c2]] ** pw2
                    out[:, a, k] += g * dua
        return out

    def _filter(self, records, direct, n_s: int, p: int):
        """Innovation records ``direct - H x`` for every record; the start-up handled here."""
        m = self.model
        if self.initial_covariance is None:
            hx = lti_outputs_many(self._F, m.H, records)
            nus = np.stack(direct) - hx
            return nus, float(np.linalg.slogdet(m.R)[1]), None
        # Time-varying Kalman filter until P_t converges, then steady state.
        P = self.initial_covariance.copy()
        Phi, H, K, R = m.Phi, m.H, m.K, m.R
        k = len(records)
        n = m.n_states
        x = np.zeros((k, n))
        nus = np.empty((k, n_s, p))
        linv_t = np.empty((n_s, p, p))
        logdet = np.empty(n_s)
        scale = max(1.0, float(np.abs(P).max()))
        t = 0
        while t < n_s:
            if np.abs(P).max() <= _P_CONVERGED * scale:
                break
            Rt = H @ P @ H.T + R
            Kt = (Phi @ P @ H.T + K @ R) @ np.linalg.inv(Rt)
            L = np.linalg.cholesky(Rt)
            linv_t[t] = np.linalg.inv(L)
            logdet[t] = 2.0 * np.sum(np.log(np.diag(L)))
            for j in range(k):
                nu_j = direct[j][t] - H @ x[j]
                nus[j, t] = nu_j
                # x+ = Phi x + G w + K_t nu; the drive b_j v_j is (G - K A) w + K y_c, so
                # G w = b_j v_j - K (y_c - A w) = b_j v_j - K direct_j.
                drive = sum(b @ v[t] for b, v in records[j])
                x[j] = Phi @ x[j] + drive - K @ direct[j][t] + Kt @ nu_j
            P = Phi @ P @ Phi.T + K @ R @ K.T - Kt @ Rt @ Kt.T
            P = (P + P.T) / 2
            t += 1
        if t < n_s:
            rest = [[(b, v[t:]) for b, v in rec] for rec in records]
            hx = lti_outputs_many(self._F, H, rest, x0=x)
            for j in range(k):
                nus[j, t:] = direct[j][t:] - hx[j]
            linv_t[t:] = self._linv
            logdet[t:] = float(np.linalg.slogdet(R)[1])
        return nus, logdet, linv_t

    # --------------------------------------------------- statsmodels-style
    def loglike_obs(self, y: np.ndarray, u: np.ndarray,
                    theta: np.ndarray | None = None) -> np.ndarray:
        """Per-sample log-likelihood terms, shape (n_samples,); zero in the burn-in.

        ``l_t = -1/2 [p ln(2 pi) + ln|R_t| + nu_t' R_t^-1 nu_t]`` (eq. 4).
        """
        ev = self.evaluate(y, u, theta)
        p = ev.e.shape[1]
        l_t = -0.5 * (p * np.log(2 * np.pi) + ev.logdet + np.sum(ev.e ** 2, axis=1))
        return np.where(ev.used, l_t, 0.0)

    def loglike(self, y: np.ndarray, u: np.ndarray, theta: np.ndarray | None = None) -> float:
        """Log-likelihood ``log p(Y; theta)`` (eq. 4) over the samples after the burn-in."""
        return float(np.sum(self.loglike_obs(y, u, theta)))

    def score_obs(self, y: np.ndarray, u: np.ndarray,
                  theta: np.ndarray | None = None) -> np.ndarray:
        """Per-sample scores ``s_t = -de_t' e_t``, shape (n_samples, d); zero in the burn-in."""
        return self.evaluate(y, u, theta).score_obs()

    def score(self, y: np.ndarray, u: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """Efficient score ``U(theta) = grad log p(Y; theta)`` (eq. 6), shape (d,)."""
        return self.score_obs(y, u, theta).sum(axis=0)

    def information_obs(self, y: np.ndarray, u: np.ndarray, theta: np.ndarray | None = None, *,
                        kind: str = "expected") -> np.ndarray:
        """Per-sample information, shape (n_samples, d, d); zero in the burn-in.

        ``kind='expected'``: ``I_t = de_t' de_t``; ``kind='observed'``:
        ``J_t = -d2 l_t / dtheta dtheta' = de_t' de_t + sum_k e_tk d2e_tk``.
        """
        _check_kind(kind)
        return self.evaluate(y, u, theta, second=kind == "observed").information_obs(kind)

    def information(self, y: np.ndarray, u: np.ndarray, theta: np.ndarray | None = None, *,
                    kind: str = "expected") -> np.ndarray:
        """Fisher information ``I(theta)`` (eqs. 7-8) summed over the used samples, (d, d)."""
        return self.information_obs(y, u, theta, kind=kind).sum(axis=0)


def _derivative_record(dw: np.ndarray, dy: tuple[int, np.ndarray] | None, Bw_j: np.ndarray,
                       A_j: np.ndarray, K: np.ndarray, p: int) -> tuple[list, np.ndarray]:
    """Filter record and direct part of one theta-derivative of the innovations.

    ``dnu = dy - A_j dw - H dx`` with ``dx+ = F dx + Bw_j dw + K dy``: ``dw`` (n, n_sub) is
    the derivative of the faulted model inputs (scaled, delayed), ``dy`` the derivative
    ``(index, values)`` of one output channel or None.
    """
    n_s = dw.shape[0]
    rec = [(Bw_j, dw)] if dw.shape[1] else []
    dirc = -dw @ A_j.T if np.any(A_j) else np.zeros((n_s, p))
    if dy is not None:
        idx, v = dy
        rec.append((K[:, [idx]], v[:, None]))
        dirc[:, idx] += v
    if not rec:  # nothing drives this record: a zero record keeps the layout
        rec = [(K[:, :1], np.zeros((n_s, 1)))]
    return rec, dirc


def _check_kind(kind: str) -> None:
    if kind not in ("expected", "observed"):
        raise MonitoringError(f"kind must be 'expected' or 'observed'; got {kind!r}")


def _n_unused(used: np.ndarray) -> int:
    """Length of the unused prefix (the burn-in); ``used`` is always ``prefix False, rest True``."""
    return int(used.shape[0] - np.count_nonzero(used))
