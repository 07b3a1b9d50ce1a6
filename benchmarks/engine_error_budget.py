"""Where the engine's afr simulation error comes from: an error budget along the fuel/air path (#11).

The baseline model's afr simulation error (``predict --horizon inf``) is 4.4 x the sensor noise
(issue #11's goal: at most 2 x). This script identifies afr from ever more of the engine's own
ground-truth channels (the oracle: the FMU's extra outputs, fmus/MODEL.md sections 1.3-1.7),
each stage removing one piece of the physics from what the model must learn:

  1 measured inputs (today)         TPS, VIgnition, fpw, maf, map, rpm, SA; quadratic
  2 + oracle fuel ratio term        + the expression maf / (fpw_eff rpm) (dead time removed)
  3 cylinder air and fuel (oracle)  mdot_cyl, mdot_fuel_cyl; quadratic (manifold filling and
                                    the wall film are done)
  4 cylinder air/fuel (oracle)      mdot_cyl / mdot_fuel_cyl; linear (the ratio is done)
  5 14.7 lambda_cyl (oracle)        linear (the same, as the FMU forms it)
  6 lambda_cyl after the variable   14.7 lambda_cyl(t - t_d(t)), the engine's transport delay
    transport delay (oracle)        rounded to samples; linear (only the UEGO lag is left)
  7 the same, delay interpolated    linear interpolation between samples, as the FMU does

and two stages that ask what a *scheduled delay block* on measured channels could give (the
delay is the oracle's, so these are upper bounds for an estimated schedule):

  8 measured inputs, each delayed   stage 1 with every input delayed by t_d(t) (rounded)
    by the variable delay
  9 ratio of measured air and fuel  maf / (fpw_eff rpm) delayed by t_d(t), linear
 10 oracle cylinder air and fuel    mdot_cyl, mdot_fuel_cyl, each delayed; quadratic (stage 3
                                    with the delay: what a polynomial of air and fuel gives)
 11 oracle air, injected fuel       mdot_cyl, mdot_fuel_inj delayed; quadratic (the wall film
                                    left to the model)
 12 measured air, oracle fuel       maf, mdot_fuel_cyl delayed; quadratic (the manifold
                                    filling left to the model)

For each: the AIC order, the delays, the innovation s.d., the s.d. of the afr simulation error on
held-out data (the same scenario with another seed: other excitation and noise; after 20 s) and
on the identification data, and the per-sample information of an afr bias on the held-out data
(I_s; the paper's 100, today's 0.74). The sensor
noise s.d. is 0.03 AFR, so the goal reads 0.06 against afr and the floor is 0.03.

Run:  python benchmarks/engine_error_budget.py [--seed 2026] [--heldout-seed 2027]
      (~3 minutes on one core; output: benchmarks/engine_error_budget.out.txt)
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TRUTH = ("transport_delay", "fpw_eff", "lambda_cyl", "mdot_fuel_cyl", "mdot_cyl",
         "mdot_fuel_inj")
MEASURED = ["TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA"]


def delayed(x: np.ndarray, delay_s: np.ndarray, h: float, interpolate: bool) -> np.ndarray:
    """``x(t - d(t))`` on the sample grid: rounded to a sample, or linearly interpolated."""
    k = np.arange(x.size, dtype=float)
    pos = np.clip(k - delay_s / h, 0.0, x.size - 1)
    if not interpolate:
        return x[np.rint(pos).astype(int)]
    return np.interp(pos, k, x)


def channels(ds, h: float) -> dict[str, np.ndarray]:
    c = {name: ds.column(name) for name in ("afr", "afr_true", *MEASURED, *TRUTH)}
    c["ratio_cyl"] = c["mdot_cyl"] / c["mdot_fuel_cyl"]
    c["afr_cyl"] = 14.7 * c["lambda_cyl"]
    c["afr_cyl_del"] = delayed(c["afr_cyl"], c["transport_delay"], h, interpolate=False)
    c["afr_cyl_del_i"] = delayed(c["afr_cyl"], c["transport_delay"], h, interpolate=True)
    for name in MEASURED:
        c[f"{name}_del"] = delayed(c[name], c["transport_delay"], h, interpolate=False)
    for name in ("mdot_cyl", "mdot_fuel_cyl", "mdot_fuel_inj"):
        c[f"{name}_del"] = delayed(c[name], c["transport_delay"], h, interpolate=False)
    c["ratio_meas_del"] = delayed(c["maf"] / (c["fpw_eff"] * c["rpm"]), c["transport_delay"], h,
                                  interpolate=False)
    return c


STAGES = [
    ("1 measured inputs (today)", MEASURED, "quadratic", []),
    ("2 + maf/(fpw_eff rpm)", MEASURED + ["fpw_eff"], "quadratic", ["maf/(fpw_eff*rpm)"]),
    ("3 cylinder air, fuel", ["mdot_cyl", "mdot_fuel_cyl"], "quadratic", []),
    ("4 cylinder air/fuel", ["ratio_cyl"], "linear", []),
    ("5 14.7 lambda_cyl", ["afr_cyl"], "linear", []),
    ("6 + variable delay", ["afr_cyl_del"], "linear", []),
    ("7 + delay interpolated", ["afr_cyl_del_i"], "linear", []),
    ("8 measured, variable delay", [f"{c}_del" for c in MEASURED], "quadratic", []),
    ("9 maf/(fpw_eff rpm), var. delay", ["ratio_meas_del"], "linear", []),
    ("10 cyl. air, fuel, var. delay", ["mdot_cyl_del", "mdot_fuel_cyl_del"], "quadratic", []),
    ("11 cyl. air, injected fuel, del.", ["mdot_cyl_del", "mdot_fuel_inj_del"], "quadratic", []),
    ("12 maf, cyl. fuel, var. delay", ["maf_del", "mdot_fuel_cyl_del"], "quadratic", []),
]


def seed_arguments(description: str) -> argparse.Namespace:
    """``--seed`` (identification) and ``--heldout-seed`` of the nominal-pair benchmarks."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--heldout-seed", type=int, default=2027)
    return ap.parse_args()


def nominal_pair(seed: int, heldout_seed: int, extra_channels: tuple[str, ...]):
    """``scenarios/paper/nominal.yaml`` simulated with two seeds (identification, held out), with
    the engine's truth channels ``extra_channels``.

    Returns
    -------
    (path, sample time, dataset of ``seed``, dataset of ``heldout_seed``, seconds)
    """
    import fmus
    from bench.cosim import Bench
    from bench.scenario import parse_scenario

    path = ROOT / "scenarios" / "paper" / "nominal.yaml"
    scen = parse_scenario(path.read_text(encoding="utf-8"), str(path))
    t0 = time.perf_counter()
    with Bench(fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu")) as bench:
        fit = bench.run(scen.with_seed(seed), extra_channels=extra_channels)
        held = bench.run(scen.with_seed(heldout_seed), extra_channels=extra_channels)
    return path, scen.sample_time, fit, held, time.perf_counter() - t0


def main() -> None:
    args = seed_arguments(__doc__.splitlines()[0])

    from identification import identify, make_basis
    from monitoring import monitor, output_bias

    path, h, fit_ds, held_ds, seconds = nominal_pair(args.seed, args.heldout_seed, TRUTH)
    fit, held = channels(fit_ds, h), channels(held_ds, h)
    print(f"data: {path.name} seed {args.seed} (identification) and {args.heldout_seed} "
          f"(held out), {fit['afr'].size} samples each, simulated in "
          f"{seconds:.1f} s")
    td = held["transport_delay"] / h
    print(f"transport delay on the held-out data: {td.min():.1f}-{td.max():.1f} samples "
          f"(median {np.median(td):.1f}); afr s.d. {held['afr'].std():.3f}; sensor noise s.d. "
          f"0.03 (goal: simulation error s.d. <= 0.06)\n")
    skip = int(round(20.0 / h))
    print(f"{'stage':32s} {'n':>3s} {'delays':>8s} {'innov sd':>8s} {'sim sd':>7s} "
          f"{'fit sd':>7s} {'I_s bias':>8s} {'s':>5s}")
    for label, inputs, kind, extra in STAGES:
        basis = make_basis(kind, inputs, extra_terms=extra)
        t1 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify({c: fit[c] for c in ["afr", *inputs]}, output_names=["afr"],
                           input_names=inputs, basis=basis, delays="auto", sample_time=h)
        seconds = time.perf_counter() - t1
        m = res.model

        def sim_sd(d: dict, against: str) -> float:
            y = d["afr"][:, None]
            u = np.column_stack([d[c] for c in inputs])
            return float((d[against] - m.predict(y, u, horizon=np.inf)[:, 0])[skip:].std())

        y = held["afr"][:, None]
        u = np.column_stack([held[c] for c in inputs])
        info = monitor(m, [output_bias("afr", name="bias")], y, u).information_per_sample
        fuel = [k for k in res.delays if k.split("_")[0] in ("fpw", "maf")] or list(res.delays)
        delays = ",".join(str(res.delays[k]) for k in fuel[:2]) or "-"
        print(f"{label:32s} {m.n_states:3d} {delays:>8s} {np.sqrt(m.R[0, 0]):8.4f} "
              f"{sim_sd(held, 'afr'):7.4f} {sim_sd(fit, 'afr'):7.4f} {info[0, 0]:8.3f} "
              f"{seconds:5.1f}", flush=True)
    print("\nsim sd: afr simulation error s.d. on the held-out data; fit sd: on the "
          "identification data;\ndelays: estimated delays of fpw, maf (stages 1, 2, 8) or of "
          "the single input [samples].")


if __name__ == "__main__":
    main()
