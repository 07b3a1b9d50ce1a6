"""Small linear Gaussian systems built directly as InnovationsModel (true model known).

Also the seeded Monte Carlo of the score statistic shared by the tests and
``benchmarks/monitoring_theory_mc.py`` (:func:`score_runs`), and hand-written oracles
(:func:`recorded_to_model`, :func:`loglike_by_loop`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from identification import Basis, InnovationsModel

#: The paper's start-up (§VI): the first 29 samples initialise the predictor.
BURN_IN = 29


def linear_model(*, quadratic: bool = False, delays: tuple[int, ...] | None = None,
                 seed: int = 3) -> InnovationsModel:
    """A 3-state, 1-output model with raw inputs ``a``, ``b`` (and their squares)."""
    rng = np.random.default_rng(seed)
    n = 3
    basis = Basis.polynomial(["a", "b"], degree=2 if quadratic else 1)
    m = basis.n_terms
    Phi = np.array([[0.6, 0.3, 0.0], [-0.3, 0.6, 0.1], [0.0, 0.0, 0.4]])
    G = rng.standard_normal((n, m)) * 0.5
    H = np.array([[1.0, 0.5, -0.4]])
    A = np.zeros((1, m))
    A[0, 0] = 0.3
    K = np.array([[0.3], [0.1], [-0.2]])
    R = np.array([[0.25]])
    return InnovationsModel(
        Phi=Phi, G=G, H=H, A=A, K=K, R=R, output_names=("y",), basis=basis,
        input_delays=delays if delays is not None else tuple([0, 1] * (m // 2)),
        term_offset=np.zeros(m), term_scale=np.ones(m), output_offset=np.array([0.5]),
        sample_time=0.1)


def inputs(n: int, rng: np.random.Generator) -> np.ndarray:
    """Raw inputs: a smooth-ish random signal around 1 (so gains are visible)."""
    e = rng.standard_normal((n, 2))
    return 1.0 + 0.5 * scipy.signal.lfilter([1.0], [1.0, -0.7], e, axis=0)


def recorded_to_model(model: InnovationsModel, faults, theta, y: np.ndarray,
                      u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Table II written out by hand (not through ``Fault.apply``): recorded data -> model data.

    Output bias ``y_c - b``, input bias ``u_c - c``, input gain ``gamma * u_c``.
    """
    y, u = np.array(y, dtype=float), np.array(u, dtype=float)
    for f, th in zip(faults, np.atleast_1d(theta)):
        if f.kind == "output_bias":
            y[:, model.output_names.index(f.channel)] -= th
        elif f.kind == "input_bias":
            u[:, model.input_channels.index(f.channel)] -= th
        elif f.kind == "input_gain":
            u[:, model.input_channels.index(f.channel)] *= th
        else:
            raise ValueError(f"no hand-written map for {f.kind}")
    return y, u


def loglike_by_loop(model: InnovationsModel, y: np.ndarray, u: np.ndarray,
                    burn_in: int) -> float:
    """Eq. 4 from a plain steady-state Kalman predictor loop, ``x(0|-1) = 0``.

    ``nu_t = y_t - y_off - H x_t - A w_t``, ``x_{t+1} = Phi x_t + G w_t + K nu_t``, summed
    over ``t >= burn_in``: an oracle independent of the monitoring package and of the
    compiled filter (``w`` through :meth:`InnovationsModel.model_inputs`).
    """
    w = model.model_inputs(u)
    Rinv = np.linalg.inv(model.R)
    p = model.n_outputs
    const = p * np.log(2 * np.pi) + np.linalg.slogdet(model.R)[1]
    x = np.zeros(model.n_states)
    ll = 0.0
    for t in range(y.shape[0]):
        nu = y[t] - model.output_offset - model.H @ x - model.A @ w[t]
        if t >= burn_in:
            ll -= 0.5 * (const + nu @ Rinv @ nu)
        x = model.Phi @ x + model.G @ w[t] + model.K @ nu
    return float(ll)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ScoreRuns:
    """Final statistics of seeded Monte Carlo records (see :func:`score_runs`).

    Attributes
    ----------
    W : (runs,) ndarray
        ``W_U(N) = U' I^-1 U`` of each record.
    U : (runs, d) ndarray
        Final cumulative score.
    information : (runs, d, d) ndarray
        Final cumulative expected information ``I(N)``.
    paths : (runs, n - burn_in - 2) ndarray
        ``W_U(t)`` for ``t = burn_in + 2 .. n - 1``.
    """

    W: np.ndarray
    U: np.ndarray
    information: np.ndarray
    paths: np.ndarray


def score_runs(model: InnovationsModel, faults, runs: int, rng: np.random.Generator, n: int, *,
               bias: float = 0.0, clog: float = 1.0, burn_in: int = BURN_IN) -> ScoreRuns:
    """``runs`` records of ``n`` samples simulated from ``model`` (fresh inputs each), scored.

    Each record: inputs :func:`inputs`, outputs ``model.simulate(u, noise=True) + bias``,
    recorded channel ``b`` divided by ``clog`` (an injector clog gamma* = clog, as the
    paper's fpw / 0.7); then the per-sample scores and expected information of ``faults``.
    """
    from monitoring import FaultModel
    from monitoring._stats import quad_inv

    fm = FaultModel(model, faults, burn_in=burn_in)
    d = fm.n_params
    W = np.empty(runs)
    Us = np.empty((runs, d))
    infos = np.empty((runs, d, d))
    paths = np.empty((runs, n - burn_in - 2))
    ib = model.input_channels.index("b")
    for r in range(runs):
        u = inputs(n, rng)
        y = model.simulate(u, rng=rng, noise=True) + bias
        if clog != 1.0:
            u[:, ib] /= clog
        ev = fm.evaluate(y, u)
        U = np.cumsum(ev.score_obs(), axis=0)
        info = np.cumsum(ev.information_obs("expected"), axis=0)
        W[r] = U[-1] @ np.linalg.solve(info[-1], U[-1])
        Us[r] = U[-1]
        infos[r] = info[-1]
        paths[r] = quad_inv(U[burn_in + 2:], info[burn_in + 2:])
    return ScoreRuns(W=W, U=Us, information=infos, paths=paths)
