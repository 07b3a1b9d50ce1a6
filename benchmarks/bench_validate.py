"""Speed of ``enginebench validate``: runs per second against workers, local and Dask.

For each scenario (default: the paper's recorded afr bias on the surrogate plant,
``scenarios/validate/bias_recorded_surrogate.yaml``, and on the engine,
``scenarios/paper/bias_recorded.yaml``), the baseline is identified once into a cache
(not timed), then the Monte Carlo of ``--runs`` replications is timed for every executor
(``local``, ``dask`` on a LocalCluster when dask.distributed is installed) and number of workers
(1, 2).  It prints wall seconds and runs/s per configuration, whether every configuration gave
the same comparisons (they must: the executor changes nothing but the time), and the main
comparisons of the last one (KS p-values, false-alarm rate, detection probability at the least N).
The goals (issue #10): 200 runs on a 2-core machine in under 60 s on the surrogate and under
5 min on the engine.  The machine may be shared: the load average is printed before and after.

Run:  python benchmarks/bench_validate.py [--runs N] [--engine-runs N] [--workers 1,2]
      [--executors local,dask] [--scenario FILE ...]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SURROGATE = ROOT / "scenarios" / "validate" / "bias_recorded_surrogate.yaml"
ENGINE = ROOT / "scenarios" / "paper" / "bias_recorded.yaml"


def _comparisons(res) -> dict:
    d = res.to_json_dict()
    d.pop("elapsed")
    return d


def bench_one(path: Path, runs: int, workers: list[int], executors: list[str],
              cache: Path) -> None:
    from bench.validate import validate

    t0 = time.perf_counter()
    validate(path, runs=1, cache_dir=cache)  # the baseline into the cache: not timed
    name = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    print(f"\n{name}: {runs} runs (baseline ready in "
          f"{time.perf_counter() - t0:.1f} s)")
    seen = []
    last = None
    for executor in executors:
        for n in workers:
            t = time.perf_counter()
            res = validate(path, runs=runs, jobs=n, executor=executor, cache_dir=cache)
            wall = time.perf_counter() - t
            seen.append(_comparisons(res))
            last = res
            print(f"  {executor:5s} workers {n}: {wall:7.1f} s  {runs / wall:6.2f} runs/s",
                  flush=True)
    same = all(s == seen[0] for s in seen)
    print(f"  identical comparisons across executors and workers: {same}")
    if last is not None:
        print("\n".join("  " + line for line in last.summary().splitlines()[1:]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="surrogate replications")
    ap.add_argument("--engine-runs", type=int, default=200, help="engine replications (0: skip)")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--executors", default="local,dask")
    ap.add_argument("--scenario", type=Path, nargs="*", default=None,
                    help="scenario files instead of the two defaults (each with --runs)")
    args = ap.parse_args(argv)
    workers = [int(w) for w in args.workers.split(",")]
    executors = [e for e in args.executors.split(",") if e]
    if "dask" in executors:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            print("dask.distributed not installed: local only")
            executors = [e for e in executors if e != "dask"]
    print(f"machine: {os.cpu_count()} CPUs; python {platform.python_version()}; "
          f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    todo = ([(p.resolve(), args.runs) for p in args.scenario] if args.scenario else
            [(SURROGATE, args.runs)] + ([(ENGINE, args.engine_runs)] if args.engine_runs else []))
    with tempfile.TemporaryDirectory(prefix="bench-validate-") as tmp:
        for path, runs in todo:
            bench_one(path, runs, workers, executors, Path(tmp))
    print(f"\nload average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
