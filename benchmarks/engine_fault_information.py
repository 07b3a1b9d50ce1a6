"""What bounds the bias information and the bias / clog separation on the engine (#11).

Issue #11 asks, on the default engine, for a predictor DC gain of an afr bias of at least 0.3
(``I_s`` at least 30 x today's 0.74) and a score correlation of bias and clog of at most 0.5 in
magnitude.  This script measures the two quantities that bound them, for the baseline models of
``benchmarks/engine_delay_schedule.py`` (fixed delays, the schedule, cross + schedule), the
oracle model of ``benchmarks/engine_error_budget.py`` stage 7 (afr on the engine's own
``14.7 lambda_cyl`` after the interpolated transport delay) and the engine itself.

1. **The bias information is the inverse long-run variance of the model error.**  Write the
   measured afr as ``y = y_det(u) + v``: ``y_det`` the model's noise-free simulation, ``v`` the
   simulation error.  A bias ``b`` adds ``b`` to ``y``; for a stationary Gaussian ``v`` the Fisher
   information about a mean shift is ``N / S_v(0)`` asymptotically (Whittle), ``S_v(0)`` the
   two-sided spectral density of ``v`` at frequency 0 (the long-run variance,
   ``sum_k cov(v_t, v_t+k)``).  The model's own figure is ``I_s = g^2 / R`` (the score of
   Larimore eq. (11) with the innovation shift ``g b``, ``g = 1 - H (I - Phi + K H)^-1 K`` the
   predictor's DC gain from afr to the innovation), and its noise model implies
   ``S_v(0) = R / g^2``.  So ``I_s ~ 1 / S_v(0)`` for every model whose noise model fits its
   error: no predictor built on a given deterministic part can hold more bias information than
   ``1 / S_v(0)``, and the goal ``I_s >= 22`` reads ``S_v(0) <= 0.045 AFR^2 x sample``.
   ``S_v(0)`` is measured here without the model's noise model: by batch means of the held-out
   simulation error, ``B var(block means)`` for blocks of ``B`` samples (a plateau in ``B`` once
   the blocks are longer than the error's correlation time).

2. **The engine's clog signature is the afr itself.**  The plant forms
   ``lambda_cyl = mdot_cyl / (14.7 mdot_fc)``; the wall film, the transport delay and the UEGO
   lag are linear in the fuel (fmus/MODEL.md §1.5, §1.7), so an injector gain ``gamma``
   scales the measured afr by ``1 / gamma`` given the recorded air and pulse width, and the
   clog's signature on the measured afr is ``d afr / d gamma = -a(t)``, ``a = 14.7 lambda_s``
   the noise-free sensor reading.  The bias's signature is 1.  With the engine as its own
   model (white sensor noise), the information matrix of (bias, clog) is
   ``(1 / sigma^2) sum [1, -a; -a, a^2]`` and the correlation is
   ``-mean(a) / rms(a) = -1 / sqrt(1 + CV^2)``, ``CV = sd(a) / mean(a)``.  The closed loop holds
   afr at 14.7 (CV ~ 0.02), so even the true model cannot separate the two faults beyond
   ``|corr| = 1 - CV^2 / 2``; ``|corr| <= 0.5`` would need ``CV >= sqrt(3)``.  The signature
   is checked on the FMU: the same seed open loop (no trim, so the pulse width is the same)
   with ``gamma = 1`` and ``0.98``, against ``afr_true(1) / gamma``.  The same signatures are
   then passed through each model's own predictor (the correlation the monitor would report if
   its deterministic part were the engine's), beside the correlation it does report.

Data: ``scenarios/paper/nominal.yaml``, seed 2026 identifies, seed 2027 is held out (as
``engine_delay_schedule.py``); figures on the held-out record after 20 s.

Run:  python benchmarks/engine_fault_information.py [--seed 2026] [--heldout-seed 2027]
      (~1 minute; output: benchmarks/engine_fault_information.out.txt)
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

# the same channels, schedule and noise as the #11 table (its import sets one BLAS thread)
from engine_delay_schedule import MEASURED, NOISE_SD, SCHEDULE  # noqa: E402

import numpy as np  # noqa: E402

TAU_UEGO = 0.08  # s, fmus/MODEL.md §1.7
I_S_TODAY = 0.736  # engine_delay_schedule.out.txt, fixed delays
BLOCKS = (250, 1000, 4000)
MODELS = [
    ("fixed", MEASURED, "quadratic", {"delays": "auto"}),
    ("schedule", MEASURED, "quadratic", {"delays": "auto", "delay_schedule": SCHEDULE}),
    ("cross+sched", MEASURED, "cross", {"delays": "auto", "delay_schedule": SCHEDULE}),
    ("oracle st.7", ["afr_cyl_del_i"], "linear", {"delays": "auto"}),
]


def uego_reading(afr_true: np.ndarray, h: float) -> np.ndarray:
    """``14.7 lambda_s``: the UEGO's first-order lag (fmus/MODEL.md §1.7) of ``afr_true``.

    For an input linear between samples: ``x[k] = a x[k-1] + (1-a) (u[k-1] + u[k]) / 2``
    to first order, ``a = exp(-h / tau)``.
    """
    import scipy.signal

    a = np.exp(-h / TAU_UEGO)
    drive = 0.5 * (afr_true + np.concatenate([afr_true[:1], afr_true[:-1]]))
    zi = scipy.signal.lfiltic([1.0 - a], [1.0, -a], [afr_true[0]], [afr_true[0]])
    return scipy.signal.lfilter([1.0 - a], [1.0, -a], drive, zi=zi)[0]


def predictor_filter(m, s: np.ndarray) -> np.ndarray:
    """The innovation's response to a signal ``s`` added to the (single) output.

    ``F[s](t) = s(t) - H x(t)``, ``x(t+1) = (Phi - K H) x(t) + K s(t)``, ``x(0) = 0``: the part
    of the one-step innovation of Larimore eq. (4)-(5) that ``s`` drives.
    """
    from identification._filter import lti_states

    x = lti_states(m.Phi - m.K @ m.H, s[:, None] @ m.K.T)
    return s - x @ m.H[0]


def dc_gain(m) -> float:
    """``g = 1 - H (I - Phi + K H)^-1 K``: the predictor's DC gain from afr to the innovation."""
    n = m.Phi.shape[0]
    return float(1.0 - (m.H @ np.linalg.solve(np.eye(n) - m.Phi + m.K @ m.H, m.K))[0, 0])


def correlation(r1: np.ndarray, r2: np.ndarray) -> float:
    return float(r1 @ r2 / np.sqrt((r1 @ r1) * (r2 @ r2)))


def open_loop_clog_check(h: float, seed: int, gamma: float) -> tuple[float, float, float]:
    """The FMU open loop with ``gamma`` and without: ``afr_true(gamma) gamma / afr_true(1) - 1``.

    Returns the median and the 99th percentile of its magnitude, and the largest relative
    change of the recorded pulse width (zero when the ECU's command is the same).
    """
    import fmus
    from bench.cosim import Bench
    from bench.scenario import parse_scenario

    base = (f"name: clog_check\nseed: {seed}\nsample_time: {h}\nsamples: 117230\n"
            "profile: identification\necu: {closed_loop: false, trim_limit: 0.25}\n"
            "injection: in_loop\nnoise: true\n")
    clean = parse_scenario(base + "faults: []\n", "clog_check")
    clogged = parse_scenario(
        base + f"faults:\n  - {{kind: injector_clog, gamma: {gamma}, onset: 0.0, ramp: 0}}\n",
        "clog_check")
    with Bench(fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu")) as bench:
        a = bench.run(clean)
        b = bench.run(clogged)
    skip = int(round(20.0 / h))
    rel = np.abs(b.column("afr_true") * gamma / a.column("afr_true") - 1.0)[skip:]
    fpw = np.abs(b.column("fpw") / a.column("fpw") - 1.0)[skip:]
    return float(np.median(rel)), float(np.quantile(rel, 0.99)), float(fpw.max())


def main() -> None:
    from engine_error_budget import (TRUTH, channels, long_run_variance, nominal_pair,
                                     seed_arguments)

    from identification import identify
    from monitoring import input_gain, monitor, output_bias

    args = seed_arguments(__doc__.splitlines()[0])
    path, h, fit_ds, held_ds, seconds = nominal_pair(args.seed, args.heldout_seed, TRUTH)
    fit, held = channels(fit_ds, h), channels(held_ds, h)
    skip = int(round(20.0 / h))
    print(f"data: {path.name} seed {args.seed} (identification) and {args.heldout_seed} (held "
          f"out), {held['afr'].size} samples each, simulated in {seconds:.1f} s; figures on the "
          f"held-out record after {skip} samples\n")

    a = uego_reading(held["afr_true"], h)
    noise = (held["afr"] - a)[skip:]  # the sensor noise plus the error of this reconstruction
    a = a[skip:]
    print("1. bias information against the long-run variance S_v(0) of the model error v "
          "(held-out simulation error)")
    print(f"   goal I_s >= {30 * I_S_TODAY:.1f} (30 x {I_S_TODAY}) <=> S_v(0) <= "
          f"{1 / (30 * I_S_TODAY):.4f}; goal g >= 0.3 <=> R / g^2 = S_v(0) <= R / 0.09\n")
    head = (f"   {'model':12s} {'n':>3s} {'sd(v)':>7s}"
            + "".join(f" {'S_v(0) B=' + str(b):>12s}" for b in BLOCKS)
            + f" {'1/S_v(0)':>9s} {'I_s':>8s} {'R/g^2':>8s} {'g':>6s} {'sqrt(R/S)':>9s}")
    print(head)
    print(f"   {'engine':12s} {'':>3s} {NOISE_SD:7.4f}"
          + "".join(f" {NOISE_SD ** 2:12.5f}" for _ in BLOCKS)
          + f" {1 / NOISE_SD ** 2:9.1f} {1 / NOISE_SD ** 2:8.1f} {NOISE_SD ** 2:8.5f} "
          f"{1.0:6.3f} {1.0:9.3f}   (the engine as its own model: v is the white sensor noise, "
          "fmus/MODEL.md §1.8)")
    bias, clog = output_bias("afr", name="bias"), input_gain("fpw", name="clog")
    separation = []
    for label, inputs, basis, opts in MODELS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify({c: fit[c] for c in ["afr", *inputs]}, output_names=["afr"],
                           input_names=inputs, basis=basis, sample_time=h, **opts)
        m = res.model
        yh = held["afr"][:, None]
        uh = np.column_stack([held[c] for c in inputs])
        v = (held["afr"] - m.predict(yh, uh, horizon=np.inf)[:, 0])[skip:]
        s0 = [long_run_variance(v, b) for b in BLOCKS]
        g = dc_gain(m)
        r = float(m.R[0, 0])
        faults = [bias, clog] if "fpw" in inputs else [bias]
        info = monitor(m, faults, yh, uh).information_per_sample
        print(f"   {label:12s} {m.n_states:3d} {v.std():7.4f}"
              + "".join(f" {s:12.5f}" for s in s0)
              + f" {1 / s0[1]:9.2f} {info[0, 0]:8.3f} {r / g ** 2:8.4f} {g:6.3f} "
              f"{np.sqrt(r / s0[1]):9.3f}", flush=True)
        ones = predictor_filter(m, np.ones(held["afr"].size))[skip:]
        sig = predictor_filter(m, -uego_reading(held["afr_true"], h))[skip:]
        reported = (float(info[0, 1] / np.sqrt(info[0, 0] * info[1, 1]))
                    if len(faults) == 2 else float("nan"))
        separation.append((label, correlation(ones, sig), reported))
    print("   (S_v(0) in AFR^2 x sample, two-sided, by batch means of B samples; I_s from "
          "monitor(); R/g^2: the S_v(0) the model's noise model implies; sqrt(R/S): the DC gain "
          "a noise model fitting the measured S_v(0) would have)\n")

    cv = a.std() / a.mean()
    print("2. bias / clog separation: the engine's clog signature -a(t), a = 14.7 lambda_s "
          "(the noise-free afr reading)")
    print(f"   a on the held-out record: mean {a.mean():.3f}, s.d. {a.std():.4f}, CV "
          f"{cv:.5f}; afr - a: s.d. {noise.std():.4f} (the sensor noise 0.03 and the error of "
          "reconstructing the UEGO lag between samples)")
    print(f"   engine as its own model (white noise): corr = -mean(a)/rms(a) = "
          f"{-a.mean() / np.sqrt(np.mean(a ** 2)):.6f}  (-1/sqrt(1+CV^2) = "
          f"{-1 / np.sqrt(1 + cv ** 2):.6f}); |corr| <= 0.5 needs CV >= {np.sqrt(3):.3f}")
    t0 = time.perf_counter()
    med, q99, dfpw = open_loop_clog_check(h, args.heldout_seed, 0.98)
    print(f"   FMU check, open loop, gamma 0.98 against 1 (seed {args.heldout_seed}): "
          f"|afr_true(gamma) gamma / afr_true(1) - 1| median {med:.2e}, 99 % {q99:.2e}; "
          f"largest pulse-width change {dfpw:.1e} ({time.perf_counter() - t0:.1f} s)")
    print("   the engine's signatures (1 and -a) through each model's predictor, against the "
          "correlation monitor() reports for bias + input_gain(fpw):")
    print(f"   {'model':12s} {'engine signatures':>18s} {'reported':>9s}")
    for label, corr_true, reported in separation:
        print(f"   {label:12s} {corr_true:18.6f} {reported:9.3f}")


if __name__ == "__main__":
    main()
