"""AIC versus state order on the engine data, as the paper's Fig. 1 (§III).

For the linear, quadratic, cubic and cross bases, each with the delays
removed (LR tests, §II) and with none removed, prints the AIC curve of the
afr model (inputs of Table I), the chosen order, and the model chosen overall
(the smallest AIC).

Data: a dataset written by ``enginebench simulate scenarios/paper/nominal.yaml -o
/tmp/nominal.csv`` (the default path; another may be given).

Orders up to 40 and past lags up to 60 are searched (with the old 30/40 both
limits bound on the engine data); a curve whose minimum is at a limit is flagged.
Why the curves differ from the paper: benchmarks/engine_investigation.py.

Run:  python benchmarks/engine_aic_curves.py [DATA] [--output afr] [--max-order 40] [--max-past-lag 60]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.dataset import read_dataset  # noqa: E402
from identification import identify  # noqa: E402

INPUTS = ["TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", nargs="?", default="/tmp/nominal.csv")
    ap.add_argument("--output", default="afr", help="output channel(s), comma-separated")
    ap.add_argument("--max-order", type=int, default=40)
    ap.add_argument("--max-past-lag", type=int, default=60)
    args = ap.parse_args()
    ds = read_dataset(args.data)
    outputs = args.output.split(",")
    data = {c: ds.column(c) for c in outputs + INPUTS}
    st = float(ds.metadata.get("sample_time", 1.0))
    print(f"data {args.data}: {ds.n_samples} samples, sample time {st} s; outputs {outputs}, "
          f"inputs {INPUTS}")
    sha = ds.metadata.get("fmu_sha256", {})
    print("FMUs: " + ", ".join(f"{k} {str(v)[:12]}" for k, v in sorted(dict(sha).items()))
          + f"; {ds.metadata.get('command', '')}\n")
    results = {}
    for basis in ("linear", "quadratic", "cubic", "cross"):
        for delays in ("auto", "none"):
            t0 = time.perf_counter()
            r = identify(data, output_names=outputs, input_names=INPUTS, basis=basis,
                         delays=delays, max_order=args.max_order, sample_time=st,
                         max_past_lag=args.max_past_lag)
            results[(basis, delays)] = r
            label = "delays removed" if delays == "auto" else "no delays removed"
            print(f"{basis:<9} {label:<18} order {r.order:>2}  past lag {r.past_lag:>2}  "
                  f"min AIC {min(v for _, v in r.criterion_curve):>14.1f}  "
                  f"{len(r.selected_terms)} terms  "
                  f"({time.perf_counter() - t0:.1f} s)"
                  + ("  [order at max-order]" if r.order_at_limit else "")
                  + ("  [past lag at max-past-lag]" if r.past_lag_at_limit else ""))
            if delays == "auto":
                dl = ", ".join(f"{k} {v}" for k, v in r.delays.items() if "^" not in k and "*" not in k)
                print(f"{'':<9} delays (samples): {dl}")
    print("\nAIC - min over all curves, per order (Fig. 1):")
    best_all = min(min(v for _, v in r.criterion_curve) for r in results.values())
    keys = list(results)
    print("order " + " ".join(f"{b[:5]}/{'d' if d == 'auto' else 'nd':<3}".rjust(12) for b, d in keys))
    n_max = max(len(r.criterion_curve) for r in results.values())
    for i in range(n_max):
        cells = []
        for k in keys:
            aic = results[k].criterion_curve
            cells.append(f"{aic[i][1] - best_all:12.1f}" if i < len(aic) else " " * 12)
        print(f"{i + 1:>5} " + " ".join(cells))
    (b, d), r = min(results.items(), key=lambda kv: min(v for _, v in kv[1].criterion_curve))
    print(f"\nchosen model: basis {b}, {'delays removed' if d == 'auto' else 'no delays removed'}, "
          f"order {r.order}, innovation variance {r.innovation_covariance.ravel().tolist()}")
    print(r.summary())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
