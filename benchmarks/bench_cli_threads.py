"""BLAS threads for the command line (run: python benchmarks/bench_cli_threads.py).

A new user saw the same ``enginebench identify`` on the 117,230-sample default data take 2.3 s on
some runs and 11-14 s on others (CVA 6.3 of 8.3 s when slow), and a steady 2.3 s with one BLAS
thread.  This times ``identify`` and ``monitor`` through :func:`bench.cli.main` with 1 and 2 BLAS
threads, on an idle machine and with one CPU-bound job beside it (a Python busy loop, one core,
bounded in time), several repeats each, and prints min / median / max wall seconds.  The result
chose the CLI's default ``--threads`` (``bench.cli.DEFAULT_THREADS``).

Each timed run is a fresh interpreter whose BLAS pools get their size from the environment
(``OPENBLAS_NUM_THREADS`` and friends, read when each library loads, so they also reach the
scipy BLAS that loads only inside a command) and from ``ENGINEBENCH_THREADS`` (the CLI's own limit,
set to the same number).  The child times ``main(argv)`` only, not the interpreter start, and
reports the pool sizes it saw, which the table shows next to each row.

Data: the embedded default scenario with ``faults: []``, simulated into a temporary directory
(``--keep DIR`` reuses or keeps it); model and scores as in the README::

    enginebench identify DATA -o model.json
    enginebench monitor model.json DATA --fault bias:output_bias:afr \\
        --fault clog:input_gain:fpw -o scores.csv

Runs are interleaved (repeat, command, load, threads) so that drift in the machine's other load
spreads over all rows instead of landing on one.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                "BLIS_NUM_THREADS", "ENGINEBENCH_THREADS")

# The timed child: main(argv) with stdout silenced; seconds and BLAS pool sizes to a JSON file.
_CHILD = """\
import contextlib, io, json, sys, time
from threadpoolctl import threadpool_info
from bench.cli import main
argv, report = json.loads(sys.argv[1]), sys.argv[2]
with contextlib.redirect_stdout(io.StringIO()):
    t = time.perf_counter()
    rc = main(argv)
    seconds = time.perf_counter() - t
pools = sorted({p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"})
with open(report, "w") as f:
    json.dump({"rc": rc, "seconds": seconds, "pools": pools}, f)
"""

# One core busy until killed or until its deadline (it cannot outlive a crashed benchmark long).
_BUSY = """\
import sys, time
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    pass
"""


def _env(threads: int) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.update({name: str(threads) for name in _THREAD_VARS})
    return env


def _cli(argv: list[str], threads: int, cwd: Path) -> tuple[float, list[int]]:
    report = cwd / "report.json"
    r = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(argv), str(report)], cwd=cwd,
                       env=_env(threads), capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise SystemExit(f"child failed ({r.returncode}): {argv}\n{r.stderr}")
    out = json.loads(report.read_text())
    if out["rc"] != 0:
        raise SystemExit(f"enginebench {' '.join(argv)} exited {out['rc']}:\n{r.stderr}")
    return out["seconds"], out["pools"]


def _timed(argv: list[str], threads: int, cwd: Path, load: bool,
           deadline: float) -> tuple[float, list[int]]:
    busy = None
    if load:
        busy = subprocess.Popen([sys.executable, "-c", _BUSY, str(deadline)])
        time.sleep(0.2)  # let it reach its loop
    try:
        return _cli(argv, threads, cwd)
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()


def _scenario_without_faults() -> str:
    from importlib.resources import files

    text = (files("bench") / "default_scenario.yaml").read_text(encoding="utf-8")
    out, n = re.subn(r"^faults:\n(?:[ \t]+-.*\n)+", "faults: []\n", text, flags=re.M)
    if n != 1:
        raise SystemExit("default_scenario.yaml: could not find its faults: block")
    return out


def _prepare(work: Path) -> tuple[Path, Path]:
    data, model = work / "data.csv", work / "model.json"
    if not data.exists():
        scen = work / "nofault.yaml"
        scen.write_text(_scenario_without_faults(), encoding="utf-8")
        print(f"simulating {data} ...", flush=True)
        _cli(["simulate", str(scen), "-o", str(data)], 1, work)
    if not model.exists():
        print(f"identifying {model} (also compiles the C kernels) ...", flush=True)
        _cli(["identify", str(data), "-o", str(model)], 1, work)
    return data, model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="runs per row (default 5)")
    ap.add_argument("--threads", default="1,2", help="BLAS thread counts (default 1,2)")
    ap.add_argument("--keep", type=Path, metavar="DIR", help="work directory to reuse/keep")
    ap.add_argument("--busy-deadline", type=float, default=300.0, metavar="S",
                    help="longest life of one busy-loop job (default 300 s)")
    opts = ap.parse_args()
    threads = [int(t) for t in opts.threads.split(",")]

    from threadpoolctl import threadpool_info

    import numpy  # noqa: F401  (so that threadpool_info sees numpy's BLAS)

    blas = {(p["internal_api"], p["version"], p["threading_layer"]) for p in threadpool_info()
            if p["user_api"] == "blas"}
    print(f"machine: {os.cpu_count()} CPUs, {len(os.sched_getaffinity(0))} usable; "
          f"python {sys.version.split()[0]}; BLAS {sorted(blas)}")
    print(f"load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")

    with tempfile.TemporaryDirectory() as tmp:
        work = opts.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        data, model = _prepare(work)
        commands = {
            "identify": ["identify", str(data), "-o", str(work / "model_t.json")],
            "monitor": ["monitor", str(model), str(data), "--fault", "bias:output_bias:afr",
                        "--fault", "clog:input_gain:fpw", "-o", str(work / "scores.csv")],
        }
        times: dict[tuple[str, str, int], list[float]] = {}
        pools: dict[tuple[str, str, int], set[int]] = {}
        for rep in range(opts.repeats):
            for name, argv in commands.items():
                for load in (False, True):
                    for n in threads:
                        s, p = _timed(argv, n, work, load, opts.busy_deadline)
                        key = (name, "busy" if load else "idle", n)
                        times.setdefault(key, []).append(s)
                        pools.setdefault(key, set()).update(p)
            print(f"repeat {rep + 1}/{opts.repeats} done", flush=True)

    print(f"load average at end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print()
    print("wall seconds of bench.cli.main(argv), one fresh interpreter per run; "
          "busy = one Python busy loop beside it")
    print(f"{'command':<9} {'machine':<7} {'threads':>7} {'pools':>6} {'runs':>4} "
          f"{'min':>7} {'median':>7} {'max':>7}")
    for (name, load, n), ts in times.items():
        seen = ",".join(str(v) for v in sorted(pools[(name, load, n)]))
        print(f"{name:<9} {load:<7} {n:>7} {seen:>6} {len(ts):>4} {min(ts):7.2f} "
              f"{statistics.median(ts):7.2f} {max(ts):7.2f}")


if __name__ == "__main__":
    main()
