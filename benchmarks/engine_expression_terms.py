"""The engine's baseline model with expression terms added to the quadratic basis (issue #11).

Run:  enginebench simulate scenarios/paper/nominal.yaml -o nominal.parquet
      python benchmarks/engine_expression_terms.py nominal.parquet

For each basis (quadratic; + maf/fpw; + maf/fpw and the log air/fuel ratio; + maf/fpw and
maf/fpw/rpm) it prints the AIC order, the fuel-path delays, the innovation variance R, the s.d.
of the afr simulation error (``predict --horizon inf``, after 20 s), the per-sample Fisher
information of the afr bias and of the injector clog on these data, their score correlation,
the NoFault maximum of W_U and the identification seconds: the figures of the issue's table.
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from bench.dataset import read_dataset
from identification import identify, make_basis
from monitoring import monitor, parse_fault

INPUTS = ["TPS", "VIgnition", "fpw", "maf", "map", "rpm", "SA"]
BASES = [("quadratic", []), ("+ maf/fpw", ["maf/fpw"]),
         ("+ maf/fpw, log ratio", ["maf/fpw", "log(maf)-log(fpw)"]),
         ("+ maf/fpw, maf/fpw/rpm", ["maf/fpw", "maf/fpw/rpm"])]


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__)
        return 2
    ds = read_dataset(argv[0])
    data = {c: ds.column(c) for c in ["afr", *INPUTS]}
    y = ds.column("afr")[:, None]
    u = np.column_stack([ds.column(c) for c in INPUTS])
    faults = [parse_fault("bias:output_bias:afr"), parse_fault("clog:input_gain:fpw")]
    skip = int(round(20.0 / float(ds.metadata.get("sample_time", 0.01))))
    print(f"{'basis':24s} {'n':>3s} {'d_fpw':>5s} {'d_maf':>5s} {'R':>8s} {'sim sd':>7s} "
          f"{'I_bias':>7s} {'I_clog':>7s} {'corr':>6s} {'H0 max':>7s} {'s':>5s}")
    for label, extra in BASES:
        basis = make_basis("quadratic", INPUTS, extra_terms=extra)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = identify(data, output_names=["afr"], input_names=INPUTS, basis=basis,
                           delays="auto", sample_time=0.01)
        seconds = time.perf_counter() - t0
        m = res.model
        err = (y - m.predict(y, u, horizon=np.inf))[skip:, 0]
        mon = monitor(m, faults, y, u)
        info = mon.information_per_sample
        corr = info[0, 1] / np.sqrt(info[0, 0] * info[1, 1])
        print(f"{label:24s} {m.n_states:3d} {res.delays['fpw']:5d} {res.delays['maf']:5d} "
              f"{m.R[0, 0]:8.5f} {err.std():7.4f} {info[0, 0]:7.3f} {info[1, 1]:7.1f} "
              f"{corr:6.3f} {np.nanmax(mon.W_U):7.1f} {seconds:5.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
