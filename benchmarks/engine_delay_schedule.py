"""The engine's baseline model with a scheduled delay block, before and after (#11).

The fuel-to-UEGO transport delay of the engine varies from 5 to 34 samples with rpm and flow
(fmus/MODEL.md §1.7: ``t_d = k_cyc 120 / N + rho V / mdot_exh``).  Here the identification
estimates it as a delay schedule ``v(t) = c1 120/rpm + c2 / maf`` (the ECU's transport-delay
table as a linear form in its two features; :mod:`identification._schedule`) on every input,
and the table of issue #11 is printed for the models

  fixed     quadratic basis, delays by the sequential tests (today's default)
  none      quadratic basis, no delay removed (the paper's "delays not removed")
  schedule  quadratic basis, the schedule on every input, then the tests on what is left
  cross, cross+sched  the same with the cross basis (quadratic and every product of two inputs)

with: the AIC order, the fuel-path delays (fpw, maf) against the engine's own transport delay
(the FMU's ``transport_delay`` channel: mean and s.d. of the difference, the share within 1 and
2 samples, on the held-out record), the afr simulation error s.d. on held-out data over the
sensor noise (0.03), the one-step innovation s.d., the predictor's DC gain from afr to the
innovation (``g = sqrt(I_s R)``; 1: a bias is not absorbed), ``I_s`` of an afr bias, the NoFault
maxima of the bias and the clog tests (on the identification record, as the paper's Figs. 2/4,
and on the held-out one), the score correlation of bias and clog, and the identification time.
Then the AIC curves (Fig. 1).

Data: ``scenarios/paper/nominal.yaml``, seed 2026 identifies, seed 2027 is held out.

Run:  python benchmarks/engine_delay_schedule.py [--seed 2026] [--heldout-seed 2027]
      (~1 minute; output: benchmarks/engine_delay_schedule.out.txt)
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

MEASURED = ["TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA"]
SCHEDULE = {"inputs": "all", "features": ["120/rpm", "1/maf"]}
NOISE_SD = 0.03
MODELS = [("fixed", "quadratic", {"delays": "auto"}), ("none", "quadratic", {"delays": "none"}),
          ("schedule", "quadratic", {"delays": "auto", "delay_schedule": SCHEDULE}),
          ("cross", "cross", {"delays": "auto"}),
          ("cross+sched", "cross", {"delays": "auto", "delay_schedule": SCHEDULE})]


def record(ds) -> dict[str, np.ndarray]:
    return {c: ds.column(c) for c in ["afr", *MEASURED, "transport_delay"]}


def fuel_delay(res, u: np.ndarray, channel: str) -> np.ndarray:
    """The model's delay of ``channel`` in samples: its tested delay plus the schedule's v(t)."""
    m = res.model
    d = np.full(u.shape[0], float(res.delays[channel]))
    sch = m.delay_schedule
    if sch is not None and channel in sch.inputs:
        d = d + m.variable_delay(u)
    return d


def main() -> None:
    from engine_error_budget import nominal_pair, seed_arguments

    from identification import identify
    from monitoring import StreamingMonitor, input_gain, monitor, output_bias

    args = seed_arguments(__doc__.splitlines()[0])
    path, h, fit_ds, held_ds, seconds = nominal_pair(args.seed, args.heldout_seed,
                                                     ("transport_delay",))
    fit, held = record(fit_ds), record(held_ds)
    td = held["transport_delay"] / h
    print(f"data: {path.name} seed {args.seed} (identification) and {args.heldout_seed} (held "
          f"out), {fit['afr'].size} samples each, simulated in {seconds:.1f} s")
    print(f"engine transport delay on the held-out record: {td.min():.1f}-{td.max():.1f} samples "
          f"(median {np.median(td):.1f}); sensor noise s.d. {NOISE_SD}\n")
    skip = int(round(20.0 / h))
    bias, clog = output_bias("afr", name="bias"), input_gain("fpw", name="clog")
    rows, curves = [], {}
    for label, basis, opts in MODELS:
        t1 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify({c: fit[c] for c in ["afr", *MEASURED]}, output_names=["afr"],
                           input_names=MEASURED, basis=basis, sample_time=h, **opts)
        seconds = time.perf_counter() - t1
        m = res.model
        curves[label] = dict(res.criterion_curve)
        r = {"label": label, "order": res.order, "seconds": seconds,
             "schedule_seconds": res.timings.get("schedule", 0.0)}
        yh = held["afr"][:, None]
        uh = np.column_stack([held[c] for c in MEASURED])
        yf = fit["afr"][:, None]
        uf = np.column_stack([fit[c] for c in MEASURED])
        r["sim_sd"] = float((held["afr"] - m.predict(yh, uh, horizon=np.inf)[:, 0])[skip:].std())
        r["innov_sd"] = float(np.sqrt(m.R[0, 0]))
        t2 = time.perf_counter()
        both = monitor(m, [bias, clog], yh, uh)
        r["batch_seconds"] = time.perf_counter() - t2
        stream = StreamingMonitor(m, [bias, clog], burn_in=both.burn_in)
        t2 = time.perf_counter()
        streamed = stream.update_many(yh, uh)["W_U"]
        r["stream_seconds"] = time.perf_counter() - t2
        r["stream_engine"] = stream.engine
        ok = np.isfinite(both.W_U) & (np.arange(both.W_U.size) > 2 * both.burn_in)
        r["stream_rel"] = float(np.max(np.abs(streamed[ok] - both.W_U[ok])
                                       / np.maximum(1.0, np.abs(both.W_U[ok]))))
        info = both.information_per_sample
        r["I_s"] = float(info[0, 0])
        r["dc_gain"] = float(np.sqrt(info[0, 0] * m.R[0, 0]))
        r["corr"] = float(info[0, 1] / np.sqrt(info[0, 0] * info[1, 1]))
        for name, f in (("bias", bias), ("clog", clog)):
            r[f"max_{name}_fit"] = float(np.nanmax(monitor(m, [f], yf, uf).W_U))
            r[f"max_{name}_held"] = float(np.nanmax(monitor(m, [f], yh, uh).W_U))
        for ch in ("fpw", "maf"):
            diff = (fuel_delay(res, uh, ch) - td)[skip:]
            r[f"delay_{ch}"] = (float(res.delays[ch]), float(diff.mean()), float(diff.std()),
                                float(np.mean(np.abs(diff) <= 1.0)),
                                float(np.mean(np.abs(diff) <= 2.0)))
        if res.schedule is not None:
            s = res.schedule
            r["schedule"] = ", ".join(
                f"{c:.2f} +- {se:.2f} x {f.name}" for c, se, f in zip(
                    s.schedule.coefficients, s.standard_errors, s.schedule.features))
            r["schedule"] += (f"  (LR vs a constant delay {s.lr_statistic:.0f}, df {s.lr_df}; "
                              f"{s.n_evaluations} likelihood evaluations on {s.n_samples} rows, "
                              f"every {s.row_step}th)")
            r["delays"] = res.delays
        rows.append(r)
        print(f"identified '{label}' in {seconds:.1f} s", flush=True)

    print(f"\n{'figure':46s}" + "".join(f"{r['label']:>14s}" for r in rows))

    def line(name: str, fmt) -> None:
        print(f"{name:46s}" + "".join(f"{fmt(r):>14s}" for r in rows))

    line("AIC order", lambda r: str(r["order"]))
    for ch in ("fpw", "maf"):
        line(f"{ch}: tested delay [samples]", lambda r, c=ch: f"{r[f'delay_{c}'][0]:.0f}")
        line(f"{ch}: model delay - truth, mean / s.d.",
             lambda r, c=ch: f"{r[f'delay_{c}'][1]:.2f} / {r[f'delay_{c}'][2]:.2f}")
        line(f"{ch}: share within 1 / 2 samples of truth",
             lambda r, c=ch: f"{r[f'delay_{c}'][3]:.2f} / {r[f'delay_{c}'][4]:.2f}")
    line("afr sim error s.d., held out", lambda r: f"{r['sim_sd']:.4f}")
    line("  / sensor noise s.d. (goal <= 2)", lambda r: f"{r['sim_sd'] / NOISE_SD:.2f}")
    line("one-step innovation s.d.", lambda r: f"{r['innov_sd']:.4f}")
    line("predictor DC gain afr -> nu (goal >= 0.3)", lambda r: f"{r['dc_gain']:.3f}")
    line("I_s afr bias [per AFR^2] (paper 100)", lambda r: f"{r['I_s']:.3f}")
    line("NoFault W_U max, bias test (paper 23)",
         lambda r: f"{r['max_bias_fit']:.1f} / {r['max_bias_held']:.1f}")
    line("NoFault W_U max, clog test (paper 63)",
         lambda r: f"{r['max_clog_fit']:.1f} / {r['max_clog_held']:.1f}")
    line("score correlation bias / clog (goal |.|<=0.5)", lambda r: f"{r['corr']:.2f}")
    line("identification [s] (schedule part)",
         lambda r: f"{r['seconds']:.1f} ({r['schedule_seconds']:.1f})")
    line("monitor bias + clog, batch / streaming [s]",
         lambda r: f"{r['batch_seconds']:.2f} / {r['stream_seconds']:.2f}")
    line("  streaming engine; W_U vs batch (rel.)",
         lambda r: f"{r['stream_engine']} {r['stream_rel']:.0e}")
    print("(W_U maxima: identification record / held-out record; monitoring on the held-out "
          "record; the W_U comparison after twice the start-up)\n")
    for r in rows:
        if "schedule" in r:
            print(f"schedule of '{r['label']}': v(t) = {r['schedule']}")
            print(f"  delays left after it (tests): {r['delays']}")
    print("\nAIC curves (Fig. 1), relative to each curve's minimum:")
    orders = sorted(set().union(*[set(c) for c in curves.values()]))
    print(f"{'order':>5s}" + "".join(f"{lab:>12s}" for lab in curves))
    lows = {lab: min(c.values()) for lab, c in curves.items()}
    for n in orders:
        print(f"{n:5d}" + "".join(
            f"{curves[lab][n] - lows[lab]:12.1f}" if n in curves[lab] else f"{'':>12s}"
            for lab in curves))


if __name__ == "__main__":
    main()
