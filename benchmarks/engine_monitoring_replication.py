"""Replication of the paper's recorded-mode fault monitoring on the engine data (§VI-IX, Figs. 2-7).

Faults are made from the NoFault record exactly as the paper does (recorded mode):

* afr bias: ``afr + 0.2`` (§VI, eq. 13); theory slope ``(0.2)^2 I_s(b)`` (eq. 14);
* injector clog: recorded ``fpw / 0.7`` (so ``gamma* = 0.7``, ``dtheta = -0.3``; §VII, the basis
  term ``fpw^2`` follows through the chain rule); theory slope ``(0.3)^2 I_s(gamma)`` (eq. 18);
* both at once (joint, marginal and projected tests, §VIII).

For each it prints the statistic on NoFault (its maximum: mismodelling, Figs. 2, 4), the
measured slope of ``W_U`` over the first 100 / 400 samples after the burn-in and over the whole
record against the theoretical ``delta_s = dtheta' I_s dtheta`` (``I_s`` from the NoFault
record) and against the slope implied by the fault's exact effect on the innovations (which
accounts for the non-quadratic log-likelihood of the clog through ``fpw^2``), and the detection
time at the chi-square threshold against the theory (least N for power 0.9, eq. 20, and the
mean path ``(h - d) / delta_s``), plus the outliers flagged (Fig. 6).
It ends with the whole-record slopes next to the paper's (4 vs 4 for the bias, 0.25 vs 0.117 for
the clog).

Data: ``enginebench simulate scenarios/paper/nominal.yaml -o /tmp/nominal.csv``; model:
``enginebench identify /tmp/nominal.csv -o /tmp/mon_engine_model.json`` (made here if missing).

Run: python benchmarks/engine_monitoring_replication.py [DATA] [--model MODEL.json] [--burn-in N]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.dataset import read_dataset  # noqa: E402
from identification import InnovationsModel  # noqa: E402
from monitoring import (  # noqa: E402
    FaultModel,
    detection_sample_size,
    input_gain,
    monitor,
    noncentrality,
    output_bias,
)


def slope(W: np.ndarray, lo: int, hi: int) -> float:
    t = np.arange(lo, hi)
    ok = np.isfinite(W[lo:hi])
    return float(np.polyfit(t[ok], W[lo:hi][ok], 1)[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", nargs="?", default="/tmp/nominal.csv")
    ap.add_argument("--model", default="/tmp/mon_engine_model.json")
    ap.add_argument("--bias", type=float, default=0.2)
    ap.add_argument("--gamma", type=float, default=0.7)
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--burn-in", type=int, default=None,
                    help="samples before the sums start (default: the model's start-up, "
                         "monitoring.startup_samples; the paper's 29 leaves the zero-state start in)")
    args = ap.parse_args(argv)
    if not Path(args.model).exists():
        print(f"identifying {args.model} from {args.data} ...")
        subprocess.run([sys.executable, "-m", "bench", "identify", args.data, "-o", args.model],
                       check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    model = InnovationsModel.load(args.model)
    ds = read_dataset(args.data)
    u = np.column_stack([ds.column(c) for c in model.input_channels])
    y = np.column_stack([ds.column(c) for c in model.output_names])
    out = model.output_names[0]
    print(f"data {args.data}: {ds.n_samples} samples; model {args.model}: "
          f"{model.n_states} states, {model.n_inputs} inputs {list(model.basis.names)}\n")
    bias = output_bias(out, name="bias")
    clog = input_gain("fpw", name="clog")
    ifpw = model.input_channels.index("fpw")
    u_clog = u.copy()
    u_clog[:, ifpw] = u[:, ifpw] / args.gamma
    y_bias = y + args.bias
    cases = [
        ("afr bias", [bias], np.array([args.bias]), y_bias, u),
        ("fpw clog", [clog], np.array([args.gamma - 1.0]), y, u_clog),
        ("both (joint)", [bias, clog], np.array([args.bias, args.gamma - 1.0]), y_bias, u_clog),
    ]
    whole: dict[str, tuple[float, float]] = {}
    for label, faults, dtheta, yf, uf in cases:
        t0 = time.perf_counter()
        nofault = monitor(model, faults, y, u, alpha=args.alpha, burn_in=args.burn_in)
        fault = monitor(model, faults, yf, uf, alpha=args.alpha, robust=True, burn_in=args.burn_in)
        el = time.perf_counter() - t0
        d = len(faults)
        Is = nofault.information_per_sample
        ds_ = noncentrality(dtheta, Is)
        b0 = nofault.burn_in
        W = fault.W_U
        n = W.shape[0]
        h = fault.threshold
        th = detection_sample_size(ds_, df=d, threshold=h, power=0.9)
        cross = fault.alarm.index
        h2 = 2 * float(np.nanmax(nofault.W_U))
        th2 = detection_sample_size(ds_, df=d, threshold=h2, power=0.9)
        hit2 = np.flatnonzero(np.nan_to_num(W, nan=-1) > h2)
        print(f"== {label}: dtheta = {dtheta.tolist()}  ({el:.2f} s for both records)")
        print("   I_s (NoFault)                 : "
              + np.array2string(Is, precision=5, separator=", ").replace("\n", ""))
        if d == 2:
            print(f"   score correlation             : {nofault.score_correlation[0, 1]:+.4f}")
        print(f"   NoFault W_U: final {nofault.statistic:.2f} (p {nofault.pvalue:.3g}), "
              f"max {np.nanmax(nofault.W_U):.2f}  (chi2({d}) 0.99-quantile {h:.2f})")
        # The slope the fault's exact (deterministic) effect implies: the recorded-mode fault
        # data share the NoFault noise, so the innovations' shift is e(fault) - e(NoFault);
        # its mean score over the fault-data information, per sample.  Equal to delta_s when
        # the data transformation is linear in theta and I_s the same on both records.
        fm = FaultModel(model, faults, burn_in=b0)
        ev0, evf = fm.evaluate(y, u), fm.evaluate(yf, uf)
        ok = evf.used
        mean_U = -np.einsum("tap,tp->a", evf.de[ok], (evf.e - ev0.e)[ok])
        info_f = np.einsum("tap,tbp->ab", evf.de[ok], evf.de[ok])
        exact = float(mean_U @ np.linalg.solve(info_f, mean_U)) / int(ok.sum())
        print(f"   slope theory delta_s          : {ds_:.5g}")
        print(f"   slope of the exact mean shift : {exact:.5g}")
        print(f"   slope measured, first 100     : {slope(W, b0, b0 + 100):.5g}")
        print(f"   slope measured, first 400     : {slope(W, b0, b0 + 400):.5g}")
        print(f"   slope measured, whole record  : {(W[-1] - d) / (n - b0):.5g}  "
              f"(W_U(N) = {W[-1]:.1f})")
        if d == 2:
            print(f"   projected final  bias {fault.W_projected[-1, 0]:.1f}  clog "
                  f"{fault.W_projected[-1, 1]:.1f};  theta_hat {fault.theta_hat.round(4).tolist()}")
        else:
            print(f"   theta_hat (one-step)          : {fault.theta_hat.round(4).tolist()}")
        print(f"   detection at h = {h:.2f}         : sample {None if cross is None else cross - b0 + 1}"
              f" after burn-in; theory least N (power 0.9) {th.n_samples}, mean path "
              f"{th.mean_path:.1f}")
        print(f"   detection at h = 2 max(NoFault) = {h2:.1f}: sample "
              f"{None if hit2.size == 0 else int(hit2[0]) - b0 + 1}; theory least N "
              f"{th2.n_samples}, mean path {th2.mean_path:.1f}")
        print(f"   outliers flagged (fault data) : {fault.outliers.flagged.size}; robust W_U(N) "
              f"{fault.W_robust[-1]:.1f}\n")
        whole[label] = ((W[-1] - d) / (n - b0), ds_, exact)
    # The paper's figures (§VI eq. 14, §VII eq. 18 and Fig. 5): measured slope vs delta_s.
    print("== measured slope of W_U (whole record) vs theoretical delta_s, here and in the paper")
    for label, paper, why in [
            ("afr bias", (4.0, 4.0), "linear in b: the slope is delta_s"),
            ("fpw clog", (0.25, 0.117), "(gamma fpw)^2 makes the LLF non-quadratic in gamma")]:
        meas, theo, exact = whole[label]
        print(f"   {label}: here {meas:.5g} vs {theo:.5g} (ratio {meas / theo:.2f}; exact mean "
              f"shift {exact:.5g}); paper {paper[0]:g} vs {paper[1]:g} (ratio "
              f"{paper[0] / paper[1]:.2f}); {why}")
    print("   (the absolute values differ from the paper's: another engine, noise level and "
          "identified model; the ratios are the comparable figures)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
