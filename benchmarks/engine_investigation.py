"""Why the engine AIC curves and bias information differ from the paper: the diagnostics.

Four hypotheses, one section each (numbers printed; nothing is asserted):

H1  static nonlinearity / operating-point offsets: the afr map
    ``afr ~ maf / (rpm (fpw - t_dead(V)))`` is not polynomial, so the deterministic
    part of the model misses per-operating-point levels and the noise model absorbs
    them with a slow (near-unit) root.  Printed: eigenvalues of ``Phi`` and
    ``Phi - K H`` nearest 1, the DC gain of the innovations filter ``y -> nu``, the
    simulation (``horizon=inf``) and one-step errors per 35 s window, the same
    model with an oracle term ``maf / (rpm (fpw - t_dead(V)))`` added to the basis,
    and FIR bounds: the residual of the best LTI map from the input terms (or from
    the ground-truth cylinder fuel/air ratio) to afr and to the cylinder afr.
H2  delays: the ground-truth fuel->UEGO delay (``transport_delay`` channel), the
    delay tests on the closed-loop run and on the same run with the lambda loop off
    (``scenarios/bench/nominal_open_loop.yaml``) and with the maf/map sensor noise off
    (``scenarios/bench/nominal_afr_noise_only.yaml``), for several NARX lag lengths and
    delay caps, the LR statistics of the first lags of fpw and maf, and the AIC
    with the tested, the open-loop and no delays.
H3  noise level: AIC order and curve with the FMU's afr noise (0.03 AFR) against a
    paper-like 0.1 AFR (``scenarios/bench/nominal_afr_noise01.yaml``).
H4  inputs and options: the inputs, basis terms and ``identify`` defaults used.

Last: the Fisher information per sample of a constant afr bias (the paper's
I_s = 100) for each model, ``I_s = g^2 / R`` with ``g`` the DC gain of ``y -> nu``.

Data: four datasets (the scenarios above and ``scenarios/paper/nominal.yaml``), simulated
with the extra ground-truth channels ``transport_delay``, ``t_dead``, ``fpw_eff``,
``lambda_cyl``, ``mdot_fuel_cyl``, ``mdot_cyl`` into ``--cache`` (default
``/tmp/enginebench_investigation``, ~15 s each) unless they are there already; or
give ``--nominal``, ``--open-loop``, ``--noise``, ``--quiet`` paths (without the
ground-truth channels those lines are skipped).  About 3 minutes on one core.
Recorded output: benchmarks/engine_investigation.out.txt.

Run:  python benchmarks/engine_investigation.py [--cache DIR] [--nominal CSV] [--open-loop CSV] [--noise CSV] [--quiet CSV] [--skip h1,h2,h3]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import inspect  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import scipy.stats  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.dataset import Dataset, read_dataset  # noqa: E402
from identification import (  # noqa: E402
    Basis,
    FunctionTerm,
    IdentificationResult,
    StateSpaceEstimate,
    estimate_delays,
    identify,
    make_basis,
)

INPUTS = ["TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA"]
EXTRA = ("transport_delay", "t_dead", "fpw_eff", "lambda_cyl", "mdot_fuel_cyl", "mdot_cyl")
SCENARIOS = {"nominal": "scenarios/paper/nominal.yaml",
             "open_loop": "scenarios/bench/nominal_open_loop.yaml",
             "noise": "scenarios/bench/nominal_afr_noise01.yaml",
             "afr_noise_only": "scenarios/bench/nominal_afr_noise_only.yaml"}
WINDOW = 3500  # samples per window of the per-operating-point tables (35 s)


# ------------------------------------------------------------------- data
def dataset(kind: str, path: str | None, cache: Path) -> Dataset:
    """The dataset ``kind`` from ``path``, or simulated into ``cache`` (kept for reruns).

    Parameters
    ----------
    kind : {"nominal", "open_loop", "noise", "afr_noise_only"}
    path : str or None
    cache : Path

    Returns
    -------
    Dataset
    """
    if path is not None:
        return read_dataset(path)
    out = cache / f"{kind}.csv"
    if out.exists():
        return read_dataset(out)
    import fmus
    from bench import load_scenario, simulate

    sc = load_scenario(ROOT / SCENARIOS[kind])
    print(f"simulating {SCENARIOS[kind]} -> {out}", flush=True)
    ds = simulate(sc, engine_fmu=fmus.ensure_fmu("engine"), ecu_fmu=fmus.ensure_fmu("ecu"),
                  extra_channels=EXTRA, command=f"engine_investigation {SCENARIOS[kind]}")
    cache.mkdir(parents=True, exist_ok=True)
    ds.write(out)
    return ds


def columns(ds: Dataset, names: list[str]) -> dict[str, np.ndarray]:
    """The named channels of ``ds`` as a mapping."""
    return {c: ds.column(c) for c in names}


def has(ds: Dataset, name: str) -> bool:
    """Whether ``ds`` records channel ``name``."""
    return name in ds.channels


# ------------------------------------------------------------- diagnostics
def dc_gain(est: StateSpaceEstimate) -> float:
    """DC gain of the innovations filter ``y -> nu``: ``1 - H (I - Phi + K H)^-1 K`` (p = 1)."""
    n = est.order
    g = np.eye(est.H.shape[0]) - est.H @ np.linalg.solve(np.eye(n) - est.Phi + est.K @ est.H,
                                                        est.K)
    return float(g[0, 0])


def nearest_one(mat: np.ndarray) -> complex:
    """The eigenvalue of ``mat`` nearest 1."""
    ev = np.linalg.eigvals(mat)
    return complex(ev[np.argmin(np.abs(ev - 1.0))])


def describe(label: str, res: IdentificationResult, orders: tuple[int, ...] = (4, 7)) -> None:
    """One line per order: poles near 1, DC gain of ``y -> nu``, R, bias information."""
    sel = res.order_selection
    for n in sorted(set(orders + (res.order,))):
        if n not in sel.orders:
            continue
        est = sel.estimates[sel.orders.index(n)]
        g = dc_gain(est)
        r = float(est.R[0, 0])
        star = "*" if n == res.order else " "
        print(f"  {label:<34} n={n:>2}{star} |eig Phi|max {np.max(np.abs(np.linalg.eigvals(est.Phi))):.4f}"
              f" (nearest 1: {nearest_one(est.Phi).real:.4f})  |eig Phi-KH|max "
              f"{np.max(np.abs(np.linalg.eigvals(est.Phi - est.K @ est.H))):.4f}  DC gain y->nu "
              f"{g:.4f}  R {r:.5f}  I_s(bias) {g * g / r:.3f}")


def window_table(ds: Dataset, res: IdentificationResult) -> None:
    """Per 35 s window: operating point, delay, means of the simulation and one-step errors."""
    y = ds.column("afr")[:, None]
    u = np.column_stack([ds.column(c) for c in INPUTS])
    model = res.model
    sim = model.predict(y, u, horizon=np.inf)[:, 0]
    nu = model.innovations(y, u)[:, 0]
    err = y[:, 0] - sim
    td = ds.column("transport_delay") / 0.01 if has(ds, "transport_delay") else None
    print(f"  {'window':>6} {'rpm':>6} {'map':>5} {'delay':>5} {'afr mean':>8} {'sim err mean':>12} "
          f"{'sim err sd':>10} {'nu mean':>8} {'nu sd':>7} {'nu r1':>6}")
    means = []
    for k in range(0, ds.n_samples - WINDOW + 1, WINDOW):
        s = slice(k + 500, k + WINDOW)  # skip the filter start-up / block change
        nu_s = nu[s] - nu[s].mean()
        r1 = float(nu_s[1:] @ nu_s[:-1] / (nu_s @ nu_s))
        means.append(err[s].mean())
        dtxt = f"{td[s].mean():5.1f}" if td is not None else "    -"
        print(f"  {k:>6} {ds.column('rpm')[s].mean():6.0f} {ds.column('map')[s].mean():5.1f} {dtxt} "
              f"{y[s, 0].mean():8.3f} {err[s].mean():12.3f} {err[s].std():10.3f} {nu[s].mean():8.4f} "
              f"{nu[s].std():7.4f} {r1:6.3f}")
    burn = 500
    print(f"  sd over windows of the mean simulation error {np.std(means):.3f} AFR; simulation "
          f"error sd {err[burn:].std():.3f}; one-step sd {nu[burn:].std():.4f}; afr sensor noise "
          f"(FMU) 0.03")


def fir_residual_sd(y: np.ndarray, z: np.ndarray, lags: range, chunk: int = 5000) -> float:
    """Residual s.d. of the least-squares FIR ``y(t) ~ c + sum_l B_l z(t - l)`` (no output lags).

    The best any linear time-invariant model driven by the columns of ``z``
    (with memory ``max(lags)``) can do deterministically: a lower bound on the
    simulation error of the identified models with the same input terms.

    Parameters
    ----------
    y : (n,) ndarray
    z : (n, m) ndarray
        Input terms (standardised here).
    lags : range
    chunk : int
        Rows per block of the Gram-matrix accumulation (memory).

    Returns
    -------
    float
    """
    z = np.asarray(z, dtype=float)
    z = z[:, None] if z.ndim == 1 else z
    z = (z - z.mean(axis=0)) / z.std(axis=0)
    y = np.asarray(y, dtype=float) - float(np.mean(y))
    lag_list = list(lags)
    big = max(lag_list)
    n = y.shape[0]
    k = len(lag_list) * z.shape[1] + 1
    gram, g, yy = np.zeros((k, k)), np.zeros(k), 0.0
    for s0 in range(big, n, chunk):
        s1 = min(s0 + chunk, n)
        x = np.hstack([z[s0 - lag:s1 - lag] for lag in lag_list] + [np.ones((s1 - s0, 1))])
        gram += x.T @ x
        g += x.T @ y[s0:s1]
        yy += float(y[s0:s1] @ y[s0:s1])
    beta = np.linalg.solve(gram + 1e-9 * np.trace(gram) / k * np.eye(k), g)
    return float(np.sqrt(max(yy - beta @ g, 0.0) / (n - big)))


def h1_fir_bounds(ds: Dataset) -> None:
    """FIR bounds: how well any LTI model can explain afr and the cylinder afr, per input set."""
    need = ("lambda_cyl", "mdot_fuel_cyl", "mdot_cyl", "afr_true")
    if not all(has(ds, c) for c in need):
        print("  (FIR bounds skipped: the dataset lacks the channels " + ", ".join(need) + ")")
        return
    u = np.column_stack([ds.column(c) for c in INPUTS])
    quad = make_basis("quadratic", INPUTS).evaluate(u)
    lam = 14.7 * ds.column("lambda_cyl")
    ratio = ds.column("mdot_fuel_cyl") / ds.column("mdot_cyl")
    rows = (
        ("14.7 lambda_cyl (no transport delay, no UEGO)", lam, "quadratic terms", quad, range(0, 40)),
        ("14.7 lambda_cyl", lam, "true cylinder fuel/air ratio", ratio, range(0, 40)),
        ("afr", ds.column("afr"), "quadratic terms", quad, range(1, 61)),
        ("afr", ds.column("afr"), "true cylinder fuel/air ratio", ratio, range(1, 61)),
        ("afr_true (lambda_cyl after the variable delay)", ds.column("afr_true"),
         "14.7 lambda_cyl itself", lam, range(1, 61)),
    )
    print("  FIR bound (least squares on input lags only; sensor noise 0.03): residual s.d. [AFR]")
    for ylab, y, zlab, z, lags in rows:
        sd = fir_residual_sd(y, z, lags)
        print(f"    {ylab:<48} on {zlab:<30} lags {lags.start}..{lags.stop - 1}: {sd:.4f} "
              f"(output s.d. {np.std(y):.4f})")


def oracle_basis(ds: Dataset) -> Basis:
    """Quadratic basis plus the physical term ``maf / (rpm (fpw - t_dead(V)))``.

    ``t_dead(V)`` is the plant's dead time, read from the dataset's ``t_dead``
    channel as a piecewise-linear table over VIgnition (ground truth, a
    diagnostic only: the ECU's own table differs by ``deadtime_scale``).
    """
    v, td = ds.column("VIgnition"), ds.column("t_dead")
    lv = np.unique(np.round(v, 6))
    table = np.array([np.median(td[np.abs(v - x) < 1e-6]) for x in lv])
    slope = np.gradient(table, lv) if lv.size > 1 else np.zeros(1)

    def tdead(x: np.ndarray) -> np.ndarray:
        return np.interp(x, lv, table)

    def dtdead(x: np.ndarray) -> np.ndarray:
        return np.interp(x, lv, slope)

    # channels (fpw, maf, rpm, VIgnition): r = maf / (rpm * q), q = fpw - t_dead(V)
    def func(x: np.ndarray) -> np.ndarray:
        q = np.maximum(x[:, 0] - tdead(x[:, 3]), 1e-3)
        return x[:, 1] / (x[:, 2] * q)

    def grad(x: np.ndarray) -> np.ndarray:
        q = np.maximum(x[:, 0] - tdead(x[:, 3]), 1e-3)
        r = x[:, 1] / (x[:, 2] * q)
        return np.column_stack([-r / q, r / x[:, 1], -r / x[:, 2], r / q * dtdead(x[:, 3])])

    def hess(x: np.ndarray) -> np.ndarray:
        # central differences of the analytic gradient, symmetrised
        k = x.shape[1]
        out = np.empty((x.shape[0], k, k))
        for j in range(k):
            h = 1e-5 * np.maximum(np.abs(x[:, j]), 1.0)
            xp, xm = x.copy(), x.copy()
            xp[:, j] += h
            xm[:, j] -= h
            out[:, :, j] = (grad(xp) - grad(xm)) / (2 * h[:, None])
        return 0.5 * (out + out.transpose(0, 2, 1))

    quad = make_basis("quadratic", INPUTS)
    term = FunctionTerm(name="maf/(rpm*(fpw-t_dead))", channels=("fpw", "maf", "rpm", "VIgnition"),
                        func=func, grad=grad, hess=hess)
    return quad.with_terms(tuple(quad.terms) + (term,))


# ----------------------------------------------------------------- sections
def h2_delays(nom: Dataset, ol: Dataset, quiet: Dataset) -> None:
    print("=" * 100 + "\nH2  delays\n" + "=" * 100)
    if has(nom, "transport_delay"):
        td = nom.column("transport_delay") / 0.01
        rpm = nom.column("rpm")
        print("ground truth fuel->UEGO transport delay [samples]: percentiles 0/5/50/95/100: "
              + " ".join(f"{v:.1f}" for v in np.percentile(td, [0, 5, 50, 95, 100])))
        for lo, hi in [(0, 900), (900, 1500), (1500, 2100), (2100, 2800), (2800, 5000)]:
            m = (rpm >= lo) & (rpm < hi)
            if m.any():
                print(f"  rpm {lo:>4}-{hi:<4}: {m.mean():5.1%} of samples, median delay "
                      f"{np.median(td[m]):5.1f}")
        print("  fpw(t) acts from t+1 (bench step 4), so the first fuel effect on afr is at lag "
              f"~{int(np.floor(td.min())) + 1}-{int(np.ceil(td.min())) + 1} at the highest rpm")
    for label, ds in (("closed loop", nom), ("open loop ", ol), ("no maf/map noise", quiet)):
        y = ds.column("afr") - ds.column("afr").mean()
        u = np.column_stack([ds.column(c) for c in INPUTS])
        us = (u - u.mean(axis=0)) / u.std(axis=0)
        for na, md in ((8, 20), (30, 20), (8, 40), (50, 40)):
            r = estimate_delays(y, us, na=na, nb=md + na // 2, alpha=0.01 / (md - 1),
                                max_delay=md, first_lag=1, names=INPUTS)
            print(f"  {label:<16} na={na:>2} max_delay={md}: "
                  + ", ".join(f"{k} {v}{'c' if c else ''}" for (k, v), c in
                              zip(r.as_dict().items(), r.capped)))
        r = estimate_delays(y, us, na=30, nb=30, alpha=1e-300, max_delay=30, first_lag=1,
                            names=INPUTS)
        crit = scipy.stats.chi2.isf(0.01 / 19, 1)
        for ch in ("fpw", "maf"):
            j = INPUTS.index(ch)
            print(f"  {label:<16} LR statistic of {ch} lags 1..12 (na=30; chi2(1) critical value at "
                  f"alpha 0.01/19: {crit:.1f}): "
                  + " ".join(f"{t.statistic:.0f}" for t in r.tests[j][:12]))
    print("  (c = capped: no significant lag up to max_delay)")
    data = columns(nom, ["afr"] + INPUTS)
    given = dict(zip(INPUTS, estimate_delays(
        ol.column("afr") - ol.column("afr").mean(),
        (lambda u: (u - u.mean(axis=0)) / u.std(axis=0))(
            np.column_stack([ol.column(c) for c in INPUTS])),
        na=8, nb=24, alpha=0.01 / 19, max_delay=20, first_lag=1, names=INPUTS).delays))
    print("  closed-loop data, quadratic basis, max_order 40: the delays that matter for the AIC")
    for lab, d in (("tested on these data", "auto"), ("from the open-loop run", given),
                   ("none removed", "none")):
        r = identify(data, output_names=["afr"], input_names=INPUTS, basis="quadratic",
                     delays=d, sample_time=0.01, max_order=40)
        print(f"    delays {lab:<24}: order {r.order:>2}, past lag {r.past_lag:>2}, min AIC "
              f"{min(v for _, v in r.criterion_curve):12.1f}, "
              f"AIC at n=7 {r.criterion_curve[6][1]:12.1f}, "
              f"R {r.innovation_covariance[0, 0]:.5f}, {r.n_samples} samples")
    print()


def h1_h4(nom: Dataset, quiet: Dataset) -> IdentificationResult:
    print("=" * 100 + "\nH1  static nonlinearity, slow noise root  /  H4 inputs and options\n"
          + "=" * 100)
    sig = inspect.signature(identify)
    print("identify defaults: " + ", ".join(
        f"{k}={v.default!r}" for k, v in sig.parameters.items()
        if k in ("basis", "delays", "max_order", "max_past_lag", "narx_lags", "alpha",
                 "max_delay", "correction", "criterion")))
    print(f"inputs ({len(INPUTS)}): {INPUTS}; quadratic basis "
          f"{len(make_basis('quadratic', INPUTS).names)} terms: "
          f"{list(make_basis('quadratic', INPUTS).names)}")
    data = columns(nom, ["afr"] + INPUTS)
    res = identify(data, output_names=["afr"], input_names=INPUTS, basis="quadratic",
                   delays="auto", sample_time=0.01, max_order=40)
    print(f"quadratic, delays removed: order {res.order}, past lag {res.past_lag}, delays "
          f"{res.delays}")
    describe("quadratic, delays removed", res, (1, 2, 4, 7, 10, 16))
    print("\nper window, the chosen quadratic model (sim err = afr - noise-free simulation; "
          "nu r1 = lag-1 autocorrelation of the innovations):")
    window_table(nom, res)
    if has(nom, "t_dead"):
        print("\noracle basis: quadratic + maf/(rpm*(fpw - t_dead(V))) (true plant dead time):")
        ob = oracle_basis(nom)
        data_o = columns(nom, ["afr"] + INPUTS)
        reso = identify(data_o, output_names=["afr"], input_names=INPUTS, basis=ob,
                        delays="auto", sample_time=0.01, max_order=40)
        print(f"  order {reso.order}, past lag {reso.past_lag}, min AIC "
              f"{min(v for _, v in reso.criterion_curve):.1f} "
              f"(quadratic {min(v for _, v in res.criterion_curve):.1f})")
        describe("quadratic + oracle term", reso, (4, 7))
        y = nom.column("afr")[:, None]
        u = np.column_stack([nom.column(c) for c in INPUTS])
        e_sim = y[500:, 0] - reso.model.predict(y, u, horizon=np.inf)[500:, 0]
        print(f"  simulation error sd {e_sim.std():.3f}")
    print("\nLTI representability, on the run with maf/map noise off "
          "(scenarios/bench/nominal_afr_noise_only.yaml):")
    h1_fir_bounds(quiet)
    print()
    return res


def h3_noise(nom: Dataset, noisy: Dataset) -> dict[str, Any]:
    print("=" * 100 + "\nH3  noise level: afr noise 0.03 (FMU default) vs 0.1 AFR\n" + "=" * 100)
    out: dict[str, Any] = {}
    for label, ds in (("afr noise 0.03", nom), ("afr noise 0.10", noisy)):
        data = columns(ds, ["afr"] + INPUTS)
        for basis, delays in (("quadratic", "auto"), ("quadratic", "none"), ("cubic", "auto"),
                              ("cross", "auto")):
            r = identify(data, output_names=["afr"], input_names=INPUTS, basis=basis,
                         delays=delays, sample_time=0.01, max_order=40)
            curve = np.array([v for _, v in r.criterion_curve])
            rel = curve - curve.min()
            pts = ", ".join(f"{n}:{rel[n - 1]:.0f}" for n in (4, 7, 10, 16, 20, 30)
                            if n <= len(rel))
            flags = ("  [order at limit]" if r.order_at_limit else "") + (
                "  [past lag at limit]" if r.past_lag_at_limit else "")
            print(f"  {label} {basis:<9} delays {delays:<4}: order {r.order:>2}, past lag "
                  f"{r.past_lag:>2}, min AIC {curve.min():11.1f}, R {r.innovation_covariance[0, 0]:.5f} (sd "
                  f"{np.sqrt(r.innovation_covariance[0, 0]):.4f}); AIC - min at n {pts}{flags}")
            out[(label, basis, delays)] = r
        describe(f"{label} quadratic delays removed", out[(label, "quadratic", "auto")], (7,))
    print()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", default="/tmp/enginebench_investigation")
    ap.add_argument("--nominal", default=None, help="closed-loop nominal dataset")
    ap.add_argument("--open-loop", default=None, help="the same run with closed_loop: false")
    ap.add_argument("--noise", default=None, help="the same run with afr_noise_std 0.1")
    ap.add_argument("--quiet", default=None,
                    help="the same run with maf_noise_rel 0 and map_noise_std 0")
    ap.add_argument("--skip", default="", help="comma-separated sections to skip: h1,h2,h3")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    cache = Path(args.cache)
    nom = dataset("nominal", args.nominal, cache)
    skip = set(filter(None, args.skip.split(",")))
    quiet = dataset("afr_noise_only", args.quiet, cache)
    if "h2" not in skip:
        h2_delays(nom, dataset("open_loop", args.open_loop, cache), quiet)
    if "h1" not in skip:
        h1_h4(nom, quiet)
    if "h3" not in skip:
        h3_noise(nom, dataset("noise", args.noise, cache))
    print("paper: quadratic delays removed 7 states, no delays 16, cubic 10, cross 15; "
          "I_s(bias) = 100 (innovation sd ~0.1 and DC gain ~1)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
