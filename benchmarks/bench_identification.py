"""Benchmark of the CVA identification (identification/_cva.py, _order.py, _identify.py).

Prints, on the 117,230-sample truth case of tests/support/systems.py
(order 7, one output, 14 input channels, delays 0..12):

1. speed and memory: CVA with its AIC curve over orders 1..30, the whole
   identification (delay tests included), ``focus="simulation"`` with its past-lag search
   and with the lag it keeps given, peak traced memory and max RSS;
2. the AIC order with the delays removed and with none removed;
3. Markov-parameter (impulse-response H2) relative error against N
   (10k, 30k, 117k) in open loop and under proportional output feedback on
   u1 (with and without reference excitation), predictor-corrected CVA next
   to plain CVA (``correction="regression"``);
3b. feedback without reference on a *delayed* input (u1 acting after 13
   samples, ``FEEDBACK_DELAYS``, ``u1 = -0.07 y``): delays estimated,
   prediction-error refinement (``refine="auto"``) next to CVA alone
   (``refine="none"``, true delays given: its delay tests cannot test u1);
4. SIPPY's CVA (``OLSims(weights="CVA")``) on the same data, timed, with the
   ratio (skipped with a note when sippy_unipi is not installed).

Run:  python benchmarks/bench_identification.py [--quick]

BLAS runs single-threaded unless OPENBLAS_NUM_THREADS/OMP_NUM_THREADS are set:
on the shared 2-core machine OpenBLAS threads contend and run small
factorisations up to 100x slower.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# the shared test systems (tests/support/systems.py) are test code, not in the installed packages
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "support"))

from identification import cva, estimate_system, identify, select_order  # noqa: E402
from identification import one_step_innovations  # noqa: E402
from systems import FEEDBACK_DELAYS, simulate_truth, truth_system  # noqa: E402

NAMES = [f"u{j}" for j in range(1, 8)] + [f"u{j}sq" for j in range(1, 8)]
N_FULL = 117230
FED = [0, 7]  # u1 and u1^2 (the fed-back input)


def h2_error(model, truth, channels=None, n_lags=300) -> float:
    """``||h_est - h_true||_F / ||h_true||_F`` over lags 0..n_lags-1 (raw units, delays included)."""
    he, ht = model.impulse_response(n_lags), truth.impulse_response(n_lags)
    if channels is not None:
        he, ht = he[:, :, channels], ht[:, :, channels]
    return float(np.linalg.norm(he - ht) / np.linalg.norm(ht))


def advanced(tc):
    """Outputs (centred) and standardised inputs with the true delays removed (one kept)."""
    mdl = tc.model
    trim = mdl.max_delay
    w = mdl.delay(tc.u)[trim:]
    y = tc.y[trim:] - tc.y[trim:].mean(0)
    return y, (w - w.mean(0)) / w.std(0)


def best_of(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def speed(repeats: int) -> None:
    print("== 1. Speed and memory (truth case, N = 117,230, 14 inputs) ==")
    tc = simulate_truth(N_FULL, rng=0)
    y, w = advanced(tc)

    def cva_and_curve():
        res = cva(y, w, max_order=30)
        return res, select_order(res, y, w, max_order=30)

    t_cva, (res, sel) = best_of(cva_and_curve, repeats)
    # the same AIC with the state-regression residual in place of the model's own innovations
    n_e = sel.n_effective
    resid_aic = [n_e * np.log(np.linalg.det(estimate_system(res, k).R)) + 2 * sel.n_parameters[k - 1]
                 for k in sel.orders]
    k_resid = sel.orders[int(np.argmin(resid_aic))]
    fresh = simulate_truth(50000, rng=998)
    fy, fw = advanced(fresh)
    v_own = one_step_innovations(sel.chosen, fy, fw)[500:].var()
    v_res = one_step_innovations(sel.estimates[k_resid - 1], fy, fw)[500:].var()
    print(f"AIC on the models' own innovations picks order {sel.order} (fresh one-step variance "
          f"{v_own:.4f}); AIC on the state-regression residual would pick {k_resid} "
          f"({v_res:.4f}); true innovation variance 0.25")
    print(f"CVA + AIC curve over orders 1..{sel.orders[-1]}: {t_cva:.3f} s "
          f"(past lag {res.past_lag}, future {res.future_horizon}; AIC order {sel.order})  "
          f"[target < 1.5 s]")
    t_id, r = best_of(lambda: identify(tc.y, tc.u, output_names=["y"], input_names=NAMES),
                      repeats)
    stages = ", ".join(f"{k} {v:.3f}" for k, v in r.timings.items() if k != "total")
    print(f"whole identify() (delay tests included): {t_id:.3f} s  [target < 3 s]  ({stages})")
    ok = r.model.input_delays == tc.model.input_delays
    print(f"  order {r.order}, delays {'all exact' if ok else 'NOT exact'}")
    # focus "simulation" with one output searches the past lag: one CVA, order selection and
    # refit per lag of ARX AIC's lag and its halvings (and per delay structure)
    t0 = time.perf_counter()
    rs = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, focus="simulation")
    t_sim = time.perf_counter() - t0
    t0 = time.perf_counter()
    identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, focus="simulation",
             past_lag=rs.past_lag)
    t_given = time.perf_counter() - t0
    lags = ", ".join(str(lag) for lag, _ in rs.model.info.get("past_lag_search", []))
    print(f"identify(focus='simulation'): {t_sim:.1f} s (order {rs.order}, past lag "
          f"{rs.past_lag} of {lags}); with that past lag given (no search): {t_given:.1f} s")
    tracemalloc.start()
    identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    data_mb = (tc.y.nbytes + tc.u.nbytes) / 2**20
    print(f"peak traced memory of identify(): {peak / 2**20:.1f} MiB (input data {data_mb:.1f} MiB); "
          f"process max RSS {rss:.0f} MiB  [target < 1 GB]")
    print()
    return tc, y, w, t_cva


def order_with_without_delays(tc) -> None:
    print("== 2. AIC order with and without the delays removed (N = 117,230) ==")
    for label, d in (("delays removed (LR tests)", "auto"), ("no delays removed", "none")):
        r = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES, delays=d)
        fresh = simulate_truth(50000, rng=999)
        nu = r.model.innovations(fresh.y, fresh.u)[500:]
        print(f"{label:<28} order {r.order:>2}, past lag {r.past_lag:>2}, min AIC "
              f"{min(v for _, v in r.criterion_curve):.1f}, fresh one-step variance {nu.var():.4f} "
              f"(true 0.25), H2 error {h2_error(r.model, tc.model):.4f}")
    print()


def markov_vs_n(seeds: int, sizes) -> None:
    print("== 3. Markov-parameter relative H2 error vs N (true delays given; AIC order) ==")
    print(f"median over {seeds} seeds; 'fed' = u1, u1^2 (the fed-back input), 'other' = the 12 others")
    header = (f"{'loop':<22}{'N':>8} | {'predictor: all':>15}{'fed':>8}{'other':>8}{'order':>7} | "
              f"{'regression: all':>16}{'fed':>8}{'other':>8}{'order':>7}")
    print(header)
    print("-" * len(header))
    true_delays = [b + 1 for b in truth_system().input_delays]
    others = [j for j in range(14) if j not in FED]
    for label, gain, ref in (("open loop", 0.0, True), ("feedback + reference", 0.1, True),
                             ("feedback, no reference", 0.1, False)):
        for n in sizes:
            row = {}
            for corr in ("predictor", "regression"):
                vals = []
                for seed in range(seeds):
                    tc = simulate_truth(n, rng=100 + seed, feedback_gain=gain, reference=ref)
                    r = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES,
                                 delays=true_delays, correction=corr, refine="none")
                    vals.append((h2_error(r.model, tc.model), h2_error(r.model, tc.model, FED),
                                 h2_error(r.model, tc.model, others), r.order))
                row[corr] = np.median(np.array(vals), axis=0)
            p, g = row["predictor"], row["regression"]
            print(f"{label:<22}{n:>8} | {p[0]:>15.4f}{p[1]:>8.4f}{p[2]:>8.4f}{p[3]:>7.1f} | "
                  f"{g[0]:>16.4f}{g[1]:>8.4f}{g[2]:>8.4f}{g[3]:>7.1f}")
    print("(without reference excitation u1 = sat(-0.1 y): u1's own response is not identifiable "
          "from the data, whatever the method)")
    print()


def feedback_delayed_input(seeds: int, sizes) -> None:
    import warnings

    print("== 3b. Feedback without reference on a delayed input (u1 = -0.07 y acts after 13 samples) ==")
    print(f"median over {seeds} seeds; PEM = identify(refine='auto'), delays by the tests; "
          "CVA = refine='none', true delays given")
    header = (f"{'N':>8} | {'PEM: all':>9}{'fed':>8}{'other':>8}{'order':>7}{'delays':>8}{'var':>8}"
              f"{'s':>7} | {'CVA: all':>9}{'fed':>8}{'other':>8}{'order':>7}")
    print(header)
    print("-" * len(header))
    tm = truth_system(delays=FEEDBACK_DELAYS)
    true_delays = [b + 1 for b in FEEDBACK_DELAYS]
    others = [j for j in range(14) if j not in FED]
    fresh = simulate_truth(N_FULL, rng=1000, feedback_gain=0.07, reference=False, model=tm)
    for n in sizes:
        pem, plain = [], []
        for seed in range(seeds):
            tc = simulate_truth(n, rng=100 + seed, feedback_gain=0.07, reference=False, model=tm)
            t0 = time.perf_counter()
            r = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES)
            dt = time.perf_counter() - t0
            ok = r.delays == dict(zip(NAMES, true_delays))
            nu = r.model.innovations(fresh.y, fresh.u)[500:]
            pem.append((h2_error(r.model, tm), h2_error(r.model, tm, FED),
                        h2_error(r.model, tm, others), r.order, float(ok), nu.var() / 0.25, dt))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c = identify(tc.y, tc.u, output_names=["y"], input_names=NAMES,
                             delays=true_delays, refine="none")
            plain.append((h2_error(c.model, tm), h2_error(c.model, tm, FED),
                          h2_error(c.model, tm, others), c.order))
        p, g = np.median(np.array(pem), axis=0), np.median(np.array(plain), axis=0)
        exact = sum(x[4] for x in pem)
        print(f"{n:>8} | {p[0]:>9.4f}{p[1]:>8.4f}{p[2]:>8.4f}{p[3]:>7.1f}{f'{exact:.0f}/{seeds}':>8}"
              f"{p[5]:>8.4f}{p[6]:>7.1f} | {g[0]:>9.4f}{g[1]:>8.4f}{g[2]:>8.4f}{g[3]:>7.1f}")
    print("(var = fresh one-step prediction-error variance / true 0.25; the CVA future correction "
          "cannot split u1's lags from y's, the order-7 prediction-error fit can because u1's "
          "13-sample delay exceeds the order)")
    print()


def sippy(tc, t_cva: float) -> None:
    print("== 4. SIPPY comparison (N = 117,230, true delays removed, order fixed at 7) ==")
    try:
        from sippy_unipi.OLSims_methods import OLSims
    except ImportError:
        print("sippy_unipi is not installed (pip install 'enginebench[compare]'); SIPPY part skipped")
        return
    true_delays = [b + 1 for b in truth_system().input_delays]
    for label, gain in (("open loop", 0.0), ("feedback + reference", 0.1)):
        case = tc if gain == 0.0 else simulate_truth(N_FULL, rng=100, feedback_gain=gain)
        y, w = advanced(case)
        sd = case.model.delay(case.u)[case.model.max_delay:].std(0)
        t0 = time.perf_counter()
        a, b, c, d = OLSims(y.T, w.T, 20, weights="CVA", fixed_order=7)[:4]
        t_sippy = time.perf_counter() - t0
        n_lags = 300
        he = np.empty((n_lags, 1, 14))
        he[0] = d
        pg = b.copy()
        for k in range(1, n_lags):
            he[k] = c @ pg
            pg = a @ pg
        he = he / sd
        ht = case.model.impulse_response(n_lags, include_delays=False)
        err = np.linalg.norm(he - ht) / np.linalg.norm(ht)
        t0 = time.perf_counter()
        ours = identify(case.y, case.u, output_names=["y"], input_names=NAMES, delays=true_delays)
        t_ours = time.perf_counter() - t0
        print(f"{label:<22} SIPPY OLSims(weights='CVA', f=20, order 7): {t_sippy:6.2f} s, Markov "
              f"error {err:.4f} | enginebench identify(): {t_ours:.2f} s (order {ours.order}), "
              f"Markov error {h2_error(ours.model, case.model):.4f}")
    print(f"time ratio SIPPY CVA (one order) / enginebench CVA + AIC curve (30 orders, "
          f"{t_cva:.3f} s): {t_sippy / t_cva:.1f}x")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one seed, one timing repeat")
    ap.add_argument("--skip-markov", action="store_true")
    ap.add_argument("--skip-sippy", action="store_true")
    args = ap.parse_args()
    print(f"BLAS threads: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"cores {os.cpu_count()}, numpy {np.__version__}\n")
    tc, _, _, t_cva = speed(1 if args.quick else 3)
    order_with_without_delays(tc)
    if not args.skip_markov:
        markov_vs_n(1 if args.quick else 3, (10000, 30000, N_FULL))
        feedback_delayed_input(1 if args.quick else 3, (10000, 30000, N_FULL))
    if not args.skip_sippy:
        sippy(tc, t_cva)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
