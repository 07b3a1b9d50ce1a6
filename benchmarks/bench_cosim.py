"""Speed of the co-simulation master against FMPy's own simulation loop.

(a) the default 117,230-sample closed-loop dataset: both FMUs, identification profile, injector clog
    in the loop (the embedded default scenario), wall time of ``Bench.run``;
(b) ``fmpy.simulate_fmu`` of the engine FMU alone, open loop (constant inputs), same 117,230
    output points at 0.01 s, recording the engine outputs the bench records;
and the ratio (a)/(b), from the same process.  Targets: ratio <= 1.0 and (a) < 5 s.

(a) times ``Bench.run`` on an open bench (instances reused, as in a sweep); (b) is FMPy's whole
``simulate_fmu`` (extract, instantiate, loop, free), as a user would call it.

Run: ``python3 benchmarks/bench_cosim.py [--repeat N]`` (best of N interleaved runs, default 3).
"""

from __future__ import annotations

import argparse
import sys
import time

import fmpy

import fmus
from bench.cosim import Bench
from bench.scenario import default_scenario

ENGINE_OUTPUTS = ["maf", "rpm", "map", "afr", "Tcool", "torque", "Texh", "afr_true",
                  "injector_gain_active", "afr_sensor_bias_active"]


def run_master(bench: Bench, scenario) -> tuple[float, int]:
    t0 = time.perf_counter()
    data = bench.run(scenario, command="benchmarks/bench_cosim.py")
    return time.perf_counter() - t0, data.n_samples


def run_fmpy(engine: str, samples: int) -> tuple[float, int]:
    t0 = time.perf_counter()
    result = fmpy.simulate_fmu(engine, stop_time=(samples - 1) * 0.01, output_interval=0.01,
                               start_values={"TPS": 12.0, "rpm_setpoint": 2000.0,
                                             "rpm_start": 2000.0, "fpw": 5.7},
                               output=ENGINE_OUTPUTS)
    return time.perf_counter() - t0, len(result)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3, help="best of N runs (default 3)")
    args = p.parse_args(argv)
    # Interleaved a, b, a, b, ... and best of each: the machine is shared, so load drifts.
    scenario = default_scenario()
    engine = str(fmus.ensure_fmu("engine"))
    a = b = float("inf")
    with Bench(engine, fmus.ensure_fmu("ecu")) as bench:
        for _ in range(args.repeat):
            ta, n = run_master(bench, scenario)
            tb, nb = run_fmpy(engine, n)
            a, b = min(a, ta), min(b, tb)
    print(f"(a) bench, engine+ecu closed loop, clog in loop: {n} samples in {a:.3f} s "
          f"({a / n * 1e6:.2f} us/sample)")
    print(f"(b) fmpy.simulate_fmu, engine alone open loop:   {nb} points  in {b:.3f} s "
          f"({b / nb * 1e6:.2f} us/point)")
    t0 = time.perf_counter()
    with Bench(engine, fmus.ensure_fmu("ecu")) as bench:
        run_master(bench, scenario)
    a_full = time.perf_counter() - t0
    print(f"(a') the same, end to end with extract/instantiate/free of both FMUs: {a_full:.3f} s")
    print(f"ratio (a)/(b) = {a / b:.3f}  (target <= 1.0; (a) target < 5 s)")
    return 0 if (a / b <= 1.0 and a < 5.0) else 1


if __name__ == "__main__":
    sys.exit(main())
