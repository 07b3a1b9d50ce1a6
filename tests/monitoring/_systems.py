"""Small linear Gaussian systems built directly as InnovationsModel (true model known)."""

from __future__ import annotations

import numpy as np
import scipy.signal

from identification import Basis, InnovationsModel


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
