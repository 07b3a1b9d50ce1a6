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

and five stages that build the ratio from *measured* channels with the physics of
fmus/MODEL.md written into the feature (grey box; the tables are read from
fmus/common/tables.h, the published calibration both FMUs start from):

 13 measured air / injected fuel    speed-density air from map and rpm (the ECU's VE model, §2.1)
                                    over the injected fuel from fpw less the ECU's dead-time table
                                    (§1.4), no film; behind the engine's delay, linear
 14 + a constant film               the same fuel through the X-tau film (§1.5) with X 0.2 and
                                    tau 0.65 s held constant (their warm mid-load values)
 15 + the film's X(map), tau(map)   the film with the tables' coolant and MAP dependence, the
                                    ECU's dead time
 16 + the plant's dead time         the same with 1.1 x the table (the plant's deadtime_scale),
                                    i.e. the physics and its parameters exactly as the plant has
                                    them, on measured map, rpm, fpw, VIgnition and Tcool
 17 16 with the engine's air        stage 16's fuel under the engine's own cylinder air (oracle):
                                    what is left to the speed-density air estimate

For each: the AIC order, the delays, the innovation s.d., the s.d. of the afr simulation error on
held-out data (the same scenario with another seed: other excitation and noise; after 20 s) and
on the identification data, the per-sample information of an afr bias on the held-out data
(I_s; the paper's 100, today's 0.74) and the long-run variance ``S_v(0)`` of the held-out
simulation error (batch means over 1000-sample blocks, AFR^2 x sample; ``1 / S_v(0)`` bounds the
bias information any noise model can give that deterministic part, see
``engine_fault_information.py``). The sensor
noise s.d. is 0.03 AFR, so the goal reads 0.06 against afr and the floor is 0.03.

Run:  python benchmarks/engine_error_budget.py [--seed 2026] [--heldout-seed 2027]
      (~3 minutes on one core; output: benchmarks/engine_error_budget.out.txt)
"""

from __future__ import annotations

import argparse
import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TRUTH = ("transport_delay", "fpw_eff", "lambda_cyl", "mdot_fuel_cyl", "mdot_cyl",
         "mdot_fuel_inj", "map_true")
MEASURED = ["TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA"]


def delayed(x: np.ndarray, delay_s: np.ndarray, h: float, interpolate: bool) -> np.ndarray:
    """``x(t - d(t))`` on the sample grid: rounded to a sample, or linearly interpolated."""
    k = np.arange(x.size, dtype=float)
    pos = np.clip(k - delay_s / h, 0.0, x.size - 1)
    if not interpolate:
        return x[np.rint(pos).astype(int)]
    return np.interp(pos, k, x)


def plant_tables(path: Path = ROOT / "fmus" / "common" / "tables.h") -> dict[str, np.ndarray]:
    """The calibration tables of fmus/common/tables.h (``static const double NAME[n] = {...};``)."""
    text = path.read_text(encoding="utf-8")
    found = re.findall(r"static const double (\w+)\[\d+\]\s*=\s*\{([^}]*)\}", text)
    return {name: np.array([float(x) for x in body.split(",")]) for name, body in found}


def film_filter(fuel: np.ndarray, x: np.ndarray, tau: np.ndarray, h: float,
                block: int = 256) -> np.ndarray:
    """Fuel into the cylinders from the injected ``fuel`` through the X-tau film (MODEL.md §1.5).

    ``m(k+1) = a_k m(k) + (1 - a_k) X_k tau_k fuel_k``, ``a_k = exp(-h / tau_k)`` (exact for a
    held injection rate), ``m(0)`` the film's steady state, and ``(1 - X) fuel + m / tau``.
    The time-varying recursion is solved in blocks of ``block`` samples by cumulative
    products (``m(s+j) = P_j (m(s) + sum_{i<j} b_{s+i} / P_{i+1})``), so no Python loop runs
    over the samples.
    """
    a = np.exp(-h / tau)
    b = (1.0 - a) * x * tau * fuel
    m = np.empty_like(fuel)
    state = x[0] * tau[0] * fuel[0]
    for s in range(0, fuel.size, block):
        e = min(s + block, fuel.size)
        prod = np.concatenate([[1.0], np.cumprod(a[s:e])])
        m[s:e] = prod[:-1] * (state + np.concatenate([[0.0], np.cumsum(b[s:e] / prod[1:])[:-1]]))
        state = prod[-1] * (state + np.sum(b[s:e] / prod[1:]))
    return (1.0 - x) * fuel + m / tau


def grey_box_air(c: dict[str, np.ndarray], tables: dict[str, np.ndarray]) -> np.ndarray:
    """Cylinder air from measured map and rpm: the ECU's speed-density model (MODEL.md §2.1,
    ``k(N, p) p`` with its ``eta_p,ECU`` and the ``eta_N`` table) [kg/s]."""
    n, p_pa = c["rpm"], c["map"] * 1000.0
    eta_p = np.maximum(0.05, (9.5 - (101325.0 / np.maximum(p_pa, 500.0)) ** (1 / 1.35)) / 8.5)
    return (eta_p * np.interp(n, tables["ETAN_RPM"], tables["ETAN_VAL"]) * 5.327e-3 * n
            / (120.0 * 89874.05) * p_pa)


def grey_box_fuel(c: dict[str, np.ndarray], h: float, tables: dict[str, np.ndarray], *,
                  film: str, dead_time_scale: float) -> np.ndarray:
    """Cylinder fuel from measured fpw, VIgnition, rpm, map and Tcool with MODEL.md's physics.

    ``k_inj (fpw - s t_dead(VIgnition)) n_cyl N / 120`` (§1.4, ``s = dead_time_scale``), then
    ``film``: "none", "constant" (X 0.2, tau 0.65 s) or "tables" (X, tau from the coolant and
    MAP tables, §1.5) [g/s].
    """
    n = c["rpm"]
    dead = dead_time_scale * np.interp(c["VIgnition"], tables["BOSCH_V"], tables["BOSCH_T"])
    fuel = 3.15e-3 * np.maximum(0.0, c["fpw"] - dead) * 8.0 * n / 120.0
    if film == "constant":
        return film_filter(fuel, np.full(n.size, 0.2), np.full(n.size, 0.65), h)
    if film == "tables":
        x = np.minimum(0.95, np.interp(c["Tcool"], tables["WW_CLT"], tables["WW_BETA_CLT"])
                       * np.interp(c["map"], tables["WW_MAPX"], tables["WW_BETA_MAP"]))
        tau = np.maximum(0.01, np.interp(c["Tcool"], tables["WW_CLT"], tables["WW_TAU_CLT"])
                         * np.interp(c["map"], tables["WW_MAPX"], tables["WW_TAU_MAP"]))
        return film_filter(fuel, x, tau, h)
    return fuel


def long_run_variance(v: np.ndarray, block: int = 1000) -> float:
    """Batch means: ``B var(block means)`` of ``v`` less its mean, blocks of ``B`` samples."""
    k = v.size // block
    means = (v[: k * block] - v.mean()).reshape(k, block).mean(axis=1)
    return float(block * means.var(ddof=1))


def channels(ds, h: float) -> dict[str, np.ndarray]:
    c = {name: ds.column(name) for name in ("afr", "afr_true", "Tcool", *MEASURED, *TRUTH)}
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
    tables = plant_tables()
    air = grey_box_air(c, tables)
    for key, film, scale in (("grey_none", "none", 1.0), ("grey_const", "constant", 1.0),
                             ("grey_tables", "tables", 1.0), ("grey_plant", "tables", 1.1)):
        fuel = np.maximum(grey_box_fuel(c, h, tables, film=film, dead_time_scale=scale), 1e-12)
        c[f"{key}_del"] = delayed(air / fuel, c["transport_delay"], h, interpolate=True)
    # stage 17: the last fuel (film from the tables, the plant's dead time) under the true air
    c["grey_air_oracle_del"] = delayed(c["mdot_cyl"] / fuel, c["transport_delay"], h,
                                       interpolate=True)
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
    ("13 grey air/fuel, no film, del.", ["grey_none_del"], "linear", []),
    ("14 + constant film", ["grey_const_del"], "linear", []),
    ("15 + film X(map), tau(map)", ["grey_tables_del"], "linear", []),
    ("16 + the plant's dead time", ["grey_plant_del"], "linear", []),
    ("17 16 with the engine's air", ["grey_air_oracle_del"], "linear", []),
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
          f"0.03 (goal: simulation error s.d. <= 0.06)")
    skip = int(round(20.0 / h))
    for label, pressure in (("measured map", held["map"]), ("noise-free map", held["map_true"])):
        air = grey_box_air({**held, "map": pressure}, plant_tables())
        rel = (1000.0 * air / held["mdot_cyl"] - 1.0)[skip:]
        print(f"speed-density air (stages 13-16) on the {label} against the engine's cylinder "
              f"air: relative error mean {rel.mean():+.4f}, s.d. {rel.std():.4f}")
    print()
    print(f"{'stage':32s} {'n':>3s} {'delays':>8s} {'innov sd':>8s} {'sim sd':>7s} "
          f"{'fit sd':>7s} {'I_s bias':>8s} {'S_v(0)':>8s} {'1/S_v(0)':>8s} {'s':>5s}")
    for label, inputs, kind, extra in STAGES:
        basis = make_basis(kind, inputs, extra_terms=extra)
        t1 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify({c: fit[c] for c in ["afr", *inputs]}, output_names=["afr"],
                           input_names=inputs, basis=basis, delays="auto", sample_time=h)
        seconds = time.perf_counter() - t1
        m = res.model

        def sim_error(d: dict) -> np.ndarray:
            y = d["afr"][:, None]
            u = np.column_stack([d[c] for c in inputs])
            return (d["afr"] - m.predict(y, u, horizon=np.inf)[:, 0])[skip:]

        y = held["afr"][:, None]
        u = np.column_stack([held[c] for c in inputs])
        info = monitor(m, [output_bias("afr", name="bias")], y, u).information_per_sample
        fuel = [k for k in res.delays if k.split("_")[0] in ("fpw", "maf")] or list(res.delays)
        delays = ",".join(str(res.delays[k]) for k in fuel[:2]) or "-"
        v = sim_error(held)
        s0 = long_run_variance(v)
        print(f"{label:32s} {m.n_states:3d} {delays:>8s} {np.sqrt(m.R[0, 0]):8.4f} "
              f"{v.std():7.4f} {sim_error(fit).std():7.4f} {info[0, 0]:8.3f} {s0:8.4f} "
              f"{1 / s0:8.2f} {seconds:5.1f}", flush=True)
    print("\nsim sd: afr simulation error s.d. on the held-out data; fit sd: on the "
          "identification data;\ndelays: estimated delays of fpw, maf (stages 1, 2, 8) or of "
          "the single input [samples];\nS_v(0): long-run variance of the held-out simulation "
          "error (batch means, 1000-sample blocks) [AFR^2 x sample].")


if __name__ == "__main__":
    main()
