"""Known systems shared by the tests and the benchmarks (not part of the installed packages).

Two families, each the truth against which an oracle test compares an estimate:

* **Truth systems of the identification oracles** (§III; CVA, order, delay and
  basis-selection tests, ``benchmarks/bench_identification.py``,
  ``bench_feedback_no_reference.py``, ``bench_basis_selection.py``):

  - :func:`truth_system` / :func:`simulate_truth` -- an order-7 innovations system
    with one output and 14 input channels (7 white multi-level signals and their
    squares, entered as channels of their own), input delays 0..12 samples
    (:data:`DEFAULT_DELAYS`, or :data:`FEEDBACK_DELAYS` with the fed-back input
    acting after 13 samples), optionally a proportional controller closing the
    loop from the output to one input (as the engine's closed-loop fuel control
    does);
  - :func:`simulate_narx_selection` -- a NARX system whose true nonlinear terms
    (:data:`NARX_TRUE_TERMS`) are known among the cubic + cross candidates;
  - :func:`simulate_delayed_feedback` -- a first-order loop closed without
    excitation through a 6-sample delay (the open-loop model stays identifiable);
  - :func:`scheduled_delay_truth` -- a first-order system whose input acts through a
    variable delay ``v = c 120/rpm (+ c_maf / maf)`` read between samples (the delay
    schedule's truth: recovery, monitoring and export tests); :func:`scheduled_delay_model`
    the model identified on it with the schedule on ``u1``.

* **Small linear Gaussian systems of the monitoring oracles** (§V-IX; score,
  distribution, isolation and alarm tests, ``benchmarks/monitoring_theory_mc.py``):

  - :func:`linear_model` -- a 3-state, 1-output :class:`~identification.InnovationsModel`
    with raw inputs ``a``, ``b`` (and their squares), built directly, so the true
    model is known; :func:`inputs` draws its raw inputs;
  - :func:`score_runs` -- the seeded Monte Carlo of the score statistic
    (:class:`ScoreRuns`), after the paper's burn-in :data:`BURN_IN`;
  - hand-written oracles independent of the monitoring package:
    :func:`recorded_to_model` (Table II) and :func:`loglike_by_loop` (eq. 4).

Every draw goes through an ``rng`` or ``seed`` argument and is frozen: tests compare
against these seeded data, so a change here changes their reference values.

Importable as ``systems``: ``tests/conftest.py`` puts this folder on ``sys.path``
(the benchmarks do the same).  It has a folder of its own because ``tests/`` on
``sys.path`` would make ``tests/identification``, ``tests/monitoring``, ``tests/bench``
and ``tests/fmus`` shadow the real packages (as namespace packages) wherever the
repository root is not on ``sys.path`` first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from identification import Basis, InnovationsModel, fractional_delay, lti_states

__all__ = [
    # identification truth systems
    "DEFAULT_DELAYS", "FEEDBACK_DELAYS", "TruthCase", "truth_system", "simulate_truth",
    "NARX_CHANNELS", "NARX_TRUE_TERMS", "simulate_narx_selection", "simulate_delayed_feedback",
    # monitoring systems, Monte Carlo and oracles
    "BURN_IN", "linear_model", "inputs", "recorded_to_model", "loglike_by_loop", "ScoreRuns",
    "score_runs",
]


# =============================================== truth systems of the identification oracles

#: Delay blocks of the 14 channels (``u1..u7, u1^2..u7^2``).
DEFAULT_DELAYS = (0, 3, 7, 12, 1, 5, 9, 2, 4, 10, 6, 0, 11, 8)
#: The same with ``u1``'s and ``u4``'s swapped: the fed-back ``u1`` then acts after 13 samples,
#: more than the order plus one, so under ``u1 = -k y`` without a reference the open-loop model
#: is still identifiable (by prediction error; ``identify(refine="auto")``).
FEEDBACK_DELAYS = (12, 3, 7, 0, 1, 5, 9, 2, 4, 10, 6, 0, 11, 8)

_LEVELS = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
# Actuator limit of the fed-back input (keeps the loop through u1^2 bounded).
_U_MAX = 3.0


@dataclass(frozen=True, slots=True, kw_only=True)
class TruthCase:
    """Simulated data of a known system.

    Attributes
    ----------
    model : InnovationsModel
        The true system (raw channels = model inputs, unit scale, zero offset).
    y : (N, 1) ndarray
    u : (N, 14) ndarray
        Raw channels ``u1..u7, u1^2..u7^2`` (``u1`` is fed back in closed loop).
    innovations : (N, 1) ndarray
        The true innovations.
    feedback_gain : float
        Proportional gain of ``u_c(t) = -k y(t) + r(t)`` (0 = open loop).
    feedback_input : int
        Index ``c`` of the fed-back channel (its square is channel ``c + 7``).
    """

    model: InnovationsModel
    y: np.ndarray
    u: np.ndarray
    innovations: np.ndarray
    feedback_gain: float
    feedback_input: int = 0


def truth_system(*, delays: tuple[int, ...] | None = None) -> InnovationsModel:
    """The order-7, 1-output, 14-input truth system (fixed, seed-independent).

    Poles ``0.9, 0.8 +- 0.3i, 0.5 +- 0.6i, 0.3, -0.6``; innovation variance
    0.25; ``A = 0``.  Input ``j`` enters the state equation through a pure
    delay ``d_j`` (default ``0, 3, 7, 12, 1, 5, 9, 2, 4, 10, 6, 0, 11, 8``),
    so it first reaches ``y`` after ``d_j + 1`` samples.
    """
    gen = np.random.default_rng(20240607)
    poles = [0.9, complex(0.8, 0.3), complex(0.5, 0.6), 0.3, -0.6]
    blocks = []
    for pl in poles:
        if isinstance(pl, complex):
            blocks.append(np.array([[pl.real, pl.imag], [-pl.imag, pl.real]]))
        else:
            blocks.append(np.array([[pl]]))
    lam = np.zeros((7, 7))
    i = 0
    for b in blocks:
        k = b.shape[0]
        lam[i:i + k, i:i + k] = b
        i += k
    t = np.eye(7) + 0.3 * gen.standard_normal((7, 7))
    phi = t @ lam @ np.linalg.inv(t)
    g = gen.standard_normal((7, 14)) * 0.5
    h = gen.standard_normal((1, 7))
    # u1 (the fed-back input) gets a positive static gain, so u1 = -k y is negative feedback.
    dc = h @ np.linalg.solve(np.eye(7) - phi, g[:, 0])
    g[:, 0] *= np.sign(dc[0])
    k_gain = 0.3 * gen.standard_normal((7, 1))
    d = delays if delays is not None else DEFAULT_DELAYS
    names = [f"u{j}" for j in range(1, 8)] + [f"u{j}sq" for j in range(1, 8)]
    return InnovationsModel(
        Phi=phi, G=g, H=h, A=np.zeros((1, 14)), K=k_gain, R=np.array([[0.25]]),
        output_names=("y",), basis=Basis.linear(names), input_delays=tuple(d),
        term_offset=np.zeros(14), term_scale=np.ones(14), output_offset=np.zeros(1),
        sample_time=1.0)


def simulate_truth(n_samples: int, *, rng: None | int | np.random.Generator = None,
                   feedback_gain: float = 0.0, reference: bool = True,
                   feedback_input: int = 0,
                   model: InnovationsModel | None = None) -> TruthCase:
    """Simulate the truth system, optionally under proportional feedback on one input.

    Parameters
    ----------
    n_samples : int
    rng : None, int or numpy.random.Generator
    feedback_gain : float
        ``k`` of ``u_c(t) = sat(-k s_c y(t) + r(t))``, saturated at +-3,
        ``s_c`` the sign of ``u_c``'s static gain (negative feedback; +1 for
        ``u1``); the loop also passes through ``u_c^2``.  0 leaves the loop
        open.
    reference : bool
        In closed loop, add a white multi-level excitation ``r(t)``;
        otherwise ``r = 0`` and ``u_c`` is the controller output alone.
    feedback_input : int
        ``c``, the white input (0..6) the controller drives: 0 (``u1``,
        delay block 0, acting after one sample) or e.g. 3 (``u4``, block 12:
        acting after 13 samples, more than the order, so the open-loop model
        stays identifiable without a reference).
    model : InnovationsModel, optional
        Default :func:`truth_system`.

    Returns
    -------
    TruthCase
    """
    gen = np.random.default_rng(rng)
    mdl = truth_system() if model is None else model
    n = int(n_samples)
    base = gen.choice(_LEVELS, size=(n, 7))
    e = gen.standard_normal((n, 1)) * np.sqrt(mdl.R[0, 0])
    if feedback_gain == 0.0:
        u = np.hstack([base, base ** 2])
        y = mdl.simulate(u, noise=False) + _noise_response(mdl, e)
        return TruthCase(model=mdl, y=y, u=u, innovations=e, feedback_gain=0.0)
    c = int(feedback_input)
    if not 0 <= c < 7:
        raise ValueError(f"feedback_input must be in 0..6; got {feedback_input}")
    r = base[:, c] if reference else np.zeros(n)
    u = np.hstack([base, base ** 2])
    # Open-loop part: every channel but u_c and u_c^2 (columns c and c + 7).
    u_open = u.copy()
    u_open[:, [c, c + 7]] = 0.0
    y_open = mdl.simulate(u_open, noise=False) + _noise_response(mdl, e)
    # Closed loop: y = y_open + response to u_c, u_c^2 (their delays >= 0, A = 0).
    d1, d8 = mdl.input_delays[c], mdl.input_delays[c + 7]
    # negative feedback whatever the sign of u_c's static gain (u1's is made positive)
    dc = float(mdl.H[0] @ np.linalg.solve(np.eye(mdl.n_states) - mdl.Phi, mdl.G[:, c]))
    k_eff = float(feedback_gain) * (1.0 if dc >= 0 else -1.0)
    g1, g8 = mdl.G[:, c].copy(), mdl.G[:, c + 7].copy()
    hh = mdl.H[0].copy()
    phi = mdl.Phi
    x = np.zeros(phi.shape[0])
    u1 = np.zeros(n)
    yv = np.empty(n)
    yo = y_open[:, 0]
    for t in range(n):
        yt = yo[t] + hh @ x
        yv[t] = yt
        u1[t] = min(max(-k_eff * yt + r[t], -_U_MAX), _U_MAX)
        drive = 0.0 * x
        if t - d1 >= 0:
            drive = drive + g1 * u1[t - d1]
        if t - d8 >= 0:
            drive = drive + g8 * u1[t - d8] ** 2
        x = phi @ x + drive
    u[:, c] = u1
    u[:, c + 7] = u1 ** 2
    return TruthCase(model=mdl, y=yv[:, None], u=u, innovations=e, feedback_gain=float(feedback_gain),
                     feedback_input=c)


def _noise_response(mdl: InnovationsModel, e: np.ndarray) -> np.ndarray:
    """``y`` of ``x(t+1) = Phi x + K e``, ``y = H x + e``."""
    x = lti_states(mdl.Phi, e @ mdl.K.T)
    return x @ mdl.H.T + e


#: Channels of the basis-selection NARX system (names as on the engine, values synthetic).
NARX_CHANNELS = ("TPS", "fpw", "rpm", "maf", "map", "SA", "VIgn")
#: Its true nonlinear-basis terms.
NARX_TRUE_TERMS = frozenset({"TPS", "fpw^2", "TPS*rpm"})


def simulate_narx_selection(seed: int, n: int = 4000, n_channels: int = 4
                            ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """A NARX system whose true terms are known, among the cubic + cross candidates.

    ``y`` is AR(2) (poles of ``1 - 0.6 z^-1 + 0.2 z^-2``) driven by
    ``0.8 TPS(t-1) + 0.5 (TPS rpm)(t-1) - 0.3 fpw^2(t-1) + 0.4 fpw^2(t-2)`` and white
    noise of s.d. 0.3; the inputs are 5-level multi-level signals on [0, 2].

    Parameters
    ----------
    seed : int
    n : int
        Samples.
    n_channels : int
        How many of :data:`NARX_CHANNELS` (>= 3; 4 channels give 22 candidate groups).

    Returns
    -------
    y : (n,) ndarray
    w : (n, n_terms) ndarray
        All candidate terms of ``Basis.polynomial(channels, degree=3, cross=True)``.
    names : tuple of str
        Their names.
    """
    rng = np.random.default_rng(seed)
    b = Basis.polynomial(NARX_CHANNELS[:n_channels], degree=3, cross=True)
    u = rng.choice([-1.0, -0.5, 0.0, 0.5, 1.0], size=(n, n_channels)) + 1.0
    w = b.evaluate(u)
    k = b.names.index
    x = np.zeros(n)
    x[1:] += 0.8 * w[:-1, k("TPS")] + 0.5 * w[:-1, k("TPS*rpm")] - 0.3 * w[:-1, k("fpw^2")]
    x[2:] += 0.4 * w[:-2, k("fpw^2")]
    y = scipy.signal.lfilter([1.0], [1.0, -0.6, 0.2], x + 0.3 * rng.standard_normal(n))
    return y, w, b.names


def simulate_delayed_feedback(n_samples: int, *, rng: None | int | np.random.Generator = None
                              ) -> dict[str, np.ndarray]:
    """A first-order loop closed without excitation through a 6-sample delay.

    ``y(t) = 0.7 y(t-1) + w(t-1) + 0.5 u(t-6) + e(t)``, ``u(t) = -0.5 y(t)``
    exactly, ``w`` white unit variance, ``e`` white with standard deviation
    0.2, zero initial conditions: the closed loop is
    ``(1 - 0.7 q^-1 + 0.25 q^-6) y = q^-1 w + e``.  The fed-back ``u`` acts
    after 6 samples, more than the order plus one, so the open-loop model
    (pole 0.7, gains 1 and 0.5) is identifiable.

    Returns
    -------
    dict with ``"y"``, ``"w"``, ``"u"`` : (n_samples,) ndarray
    """
    gen = np.random.default_rng(rng)
    n = int(n_samples)
    w = gen.standard_normal(n)
    e = 0.2 * gen.standard_normal(n)
    den = [1.0, -0.7, 0.0, 0.0, 0.0, 0.0, 0.25]
    y = scipy.signal.lfilter([0.0, 1.0], den, w) + scipy.signal.lfilter([1.0], den, e)
    return {"y": y, "w": w, "u": -0.5 * y}


# ================================= linear Gaussian systems of the monitoring oracles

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
    # imported here, so that the identification tests do not depend on the monitoring package
    from monitoring import FaultModel, quad_inv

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


def smooth_level(rng: np.random.Generator, n: int, lo: float, hi: float, hold: int) -> np.ndarray:
    """A smooth random level: uniform steps in ``[lo, hi]`` held ``hold`` samples, low-passed."""
    steps = rng.uniform(lo, hi, n // hold + 1)
    return scipy.signal.lfilter([0.02], [1, -0.98], np.repeat(steps, hold)[:n] - steps[0]) + steps[0]


def scheduled_delay_truth(seed: int, n: int = 20000, *, c: float = 100.0,
                          c_maf: float | None = None, noise_sd: float = 0.3
                          ) -> tuple[np.ndarray, np.ndarray]:
    """``y = 1/(1 - 0.7 z^-1) [x1 + 0.5 x1(t-1) + 0.8 u2(t-1) + e]``, ``e ~ N(0, noise_sd^2)``,
    ``x1(t) = u1(s - v(s))``, ``s = t - 1``, ``v = c 120/rpm (+ c_maf / maf)`` (read between
    samples, :func:`identification.fractional_delay`).  ``rpm`` a smooth level in [700, 3000]
    (``v`` from 4 to 17 samples at ``c = 100``); with ``c_maf`` a fourth channel ``maf``, a
    smooth level in [5, 40] with its own steps (not collinear with ``rpm``).  ``c = 0`` without
    ``c_maf`` is the constant-delay truth ``x1(t) = u1(t - 1)``.

    Returns
    -------
    y : (n, 1) ndarray
    u : (n, 3 or 4) ndarray
        ``u1, u2, rpm[, maf]``.
    """
    rng = np.random.default_rng(seed)
    rpm = smooth_level(rng, n, 700.0, 3000.0, 500)
    u1 = rng.standard_normal(n)
    u2 = rng.standard_normal(n)
    cols = [u1, u2, rpm]
    v = c * 120.0 / rpm
    if c_maf is not None:
        maf = smooth_level(rng, n, 5.0, 40.0, 370)
        cols.append(maf)
        v = v + c_maf / maf
    x1 = fractional_delay(u1, 1, v)
    e = noise_sd * rng.standard_normal(n)
    y = scipy.signal.lfilter([1.0], [1, -0.7], x1 + 0.5 * np.r_[0.0, x1[:-1]]
                             + 0.8 * np.r_[0.0, u2[:-1]] + e)
    return y[:, None], np.column_stack(cols)


#: The schedule of :func:`scheduled_delay_model`: ``u1`` delayed by ``c 120/rpm``.
SCHEDULE_ON_U1 = {"inputs": ["u1"], "features": ["120/rpm"], "max_delay": 40}


def scheduled_delay_model(*, sample_time: float = 1.0) -> InnovationsModel:
    """The model identified (``basis="quadratic"``) on :func:`scheduled_delay_truth` seed 0,
    20000 samples, with :data:`SCHEDULE_ON_U1`: scheduled terms ``u1, u1^2``, features reading
    ``rpm``."""
    from identification import identify

    y, u = scheduled_delay_truth(0, 20000)
    m = identify(y, u, output_names=["y"], input_names=["u1", "u2", "rpm"], basis="quadratic",
                 delay_schedule=SCHEDULE_ON_U1, sample_time=sample_time).model
    assert m.delay_schedule is not None and m.delay_schedule.channels == ("rpm",)
    assert [m.basis.names[j] for j in m.scheduled_terms] == ["u1", "u1^2"]
    return m
