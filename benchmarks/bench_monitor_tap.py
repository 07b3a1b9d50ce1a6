"""Cost of a monitor FMU in the co-simulation loop (``Bench.run(monitor=MonitorTap(...))``).

The default scenario's NoFault data (``bench/default_scenario.yaml``, 117,230 samples) is
simulated, a linear model of afr is identified on it, its monitor FMU (bias on afr, clog on
fpw) is exported, and the same scenario is co-simulated with and without the monitor FMU in the
loop (median of ``--repeat``).  It prints both times, the cost per sample of the tap, and how
far the tap's W_U is from the streaming monitor's (the same C kernel in Python: must be
bit-identical) and from the batch monitor's on the same data (max relative error; issue #10 asks
1e-10), overall and where the information matrix is conditioned below 1e6 (the first valid
samples after the burn-in have cond(I) up to ~1e9, where any two evaluation orders differ by
about cond(I) x 1e-16 x W).

Run:  python benchmarks/bench_monitor_tap.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    import fmus
    from bench.cosim import Bench
    from bench.export import build_monitor_fmu
    from bench.monitor_tap import MonitorTap
    from bench.scenario import parse_scenario
    from identification import identify
    from monitoring import StreamingMonitor, input_gain, monitor, output_bias

    text = (ROOT / "bench" / "default_scenario.yaml").read_text(encoding="utf-8")
    scen = parse_scenario(text, "default_scenario.yaml")
    outputs, inputs = ("afr",), ("TPS", "VIgnition", "fpw", "SA", "rpm")
    faults = [output_bias("afr", name="bias"), input_gain("fpw", name="clog")]
    with Bench(fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu")) as bench, \
            tempfile.TemporaryDirectory() as tmp:
        from dataclasses import replace

        nofault = replace(scen, faults=())
        data = bench.run(nofault)
        model = identify({c: data.column(c) for c in outputs + inputs}, output_names=outputs,
                         input_names=inputs, basis="linear", sample_time=scen.sample_time,
                         max_order=12).model
        fmu = build_monitor_fmu(model, faults, Path(tmp) / "monitor.fmu")
        plain, tapped = [], []
        with MonitorTap(fmu) as tap:
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                bench.run(nofault)
                plain.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                with_tap = bench.run(nofault, monitor=tap)
                tapped.append(time.perf_counter() - t0)
        y = with_tap.column("afr")[:, None]
        u = np.column_stack([with_tap.column(c) for c in inputs])
        res = monitor(model, faults, y, u)
        ok = np.isfinite(res.W_U)
        w_tap = with_tap.column("W_U")
        rel = np.abs(w_tap - res.W_U) / np.maximum(1.0, np.abs(res.W_U))
        cond = np.full(len(rel), np.inf)
        cond[ok] = np.linalg.cond(res.information[ok])
        stream = StreamingMonitor(model, faults, engine="c").update_many(y, u)["W_U"]
        same = np.array_equal(np.nan_to_num(stream), w_tap)
        worst = int(np.flatnonzero(ok)[np.argmax(rel[ok])])
    n = scen.samples
    a, b = statistics.median(plain), statistics.median(tapped)
    print(f"samples {n}, model order {model.n_states}, {len(faults)} faults")
    print(f"co-simulation without the monitor FMU {a:.2f} s, with it {b:.2f} s (median of "
          f"{args.repeat}): +{100 * (b - a) / a:.0f} %, {1e6 * (b - a) / n:.2f} us per sample")
    print(f"W_U of the FMU in the loop vs monitoring.StreamingMonitor (C kernel): "
          f"{'bit-identical' if same else 'DIFFERENT'}")
    print(f"W_U of the FMU in the loop vs monitoring.monitor (batch): max relative error "
          f"{rel[ok].max():.1e} at sample {worst} (cond(I) {cond[worst]:.1e}, W_U "
          f"{res.W_U[worst]:.3g}); where cond(I) < 1e6 ({int((cond < 1e6).sum())} samples): "
          f"{rel[cond < 1e6].max():.1e}")


if __name__ == "__main__":
    main()
