"""Wall time of the scenario catalogue as virtual tests (run: python benchmarks/bench_suite.py).

Three timed runs of ``enginebench run`` on ``scenarios/`` (each a fresh interpreter, ``--jobs``
worker processes, default 2):

1. *cold*: the whole catalogue into a fresh temporary output directory, so its cache
   (``OUT/cache/``: datasets, models, measurements) starts empty and every scenario is simulated,
   its baseline identified and monitored;
2. *warm*: the same command again on the same output directory, ``--warm-repeats`` times (default
   3): every dataset, model and measurement comes from the cache; only the interpreter and worker
   start-up, loading, the checks and the outputs' bookkeeping remain;
3. *ci cold*: ``--tags ci`` into another fresh directory (the subset CI runs; goal under 5 minutes
   on a 2-core machine).

It prints each run's wall seconds, the suite's own summary line (passed / failed, its elapsed
time) and the warm/cold ratio with the median warm run (goal: under 10 %), plus the per-scenario
lines of the cold run and the load average before and after (the machine may be shared).
A run that fails (an expectation that does not hold) is reported, not hidden: the exit status is
1 when any run failed.  The commands run from a temporary directory with absolute paths, so the
packages are those of the environment (``PYTHONPATH`` is passed through).

Recorded output: benchmarks/bench_suite.out.txt.

Run:  python benchmarks/bench_suite.py [--jobs N] [--warm-repeats K] [--scenarios DIR] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUMMARY = re.compile(r"^(\d+) passed, (\d+) failed \((\d+) scenario\(s\), ([0-9.]+) s\)$")


def enginebench_run(paths: list[str], out: Path, jobs: int, extra: list[str], cwd: Path
                    ) -> tuple[float, int, list[str]]:
    """Wall seconds, exit status and stdout lines of one ``enginebench run``."""
    cmd = [sys.executable, "-m", "bench", "run", *paths, "--out", str(out), "--jobs", str(jobs),
           *extra]
    env = dict(os.environ)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    lines = proc.stdout.splitlines()
    if proc.returncode not in (0, 1):
        sys.stderr.write(proc.stdout + proc.stderr)
    return wall, proc.returncode, lines


def summary_of(lines: list[str]) -> str:
    """The suite's summary line (``N passed, M failed (K scenario(s), T s)``)."""
    return next((ln for ln in lines if SUMMARY.match(ln)), "(no summary line)")


def catalogue_setup(argv: list[str] | None, description: str, prefix: str, warm_help: str
                    ) -> tuple[argparse.Namespace, str, Path]:
    """The catalogue benchmarks' arguments (``--jobs``, ``--warm-repeats``, ``--scenarios``,
    ``--keep``), parsed; the catalogue's absolute path; the output base directory (made); and
    the machine, catalogue and load-average lines printed."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--warm-repeats", type=int, default=3, help=warm_help)
    ap.add_argument("--scenarios", default=str(ROOT / "scenarios"),
                    help="the catalogue directory (default scenarios/)")
    ap.add_argument("--keep", type=Path, default=None,
                    help="keep the output directories under DIR (default: a temporary one, "
                         "removed)")
    args = ap.parse_args(argv)
    scen = str(Path(args.scenarios).resolve())
    base = Path(tempfile.mkdtemp(prefix=prefix)) if args.keep is None else args.keep
    base.mkdir(parents=True, exist_ok=True)
    print(f"machine: {os.cpu_count()} CPUs, {len(os.sched_getaffinity(0))} usable; python "
          f"{platform.python_version()}; --jobs {args.jobs}")
    shown = Path(scen).relative_to(ROOT) if Path(scen).is_relative_to(ROOT) else scen
    print(f"catalogue: {shown}")  # repository-relative: no machine path in the saved output
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}\n")
    return args, scen, base


def main(argv: list[str] | None = None) -> int:
    args, scen, base = catalogue_setup(
        argv, __doc__.splitlines()[0], "bench_suite-",
        "warm runs on the cold run's cache (default 3; the median is the figure)")
    cold_out, ci_out = base / "catalogue", base / "ci"
    for d in (cold_out, ci_out):
        shutil.rmtree(d, ignore_errors=True)
    status = 0
    try:
        cold, rc1, lines1 = enginebench_run([scen], cold_out, args.jobs, [], base)
        warms = [enginebench_run([scen], cold_out, args.jobs, [], base)
                 for _ in range(max(1, args.warm_repeats))]
        ci, rc3, lines3 = enginebench_run([scen], ci_out, args.jobs, ["--tags", "ci"], base)
        status = int(any(rc != 0 for rc in (rc1, rc3, *(w[1] for w in warms))))
        print("the cold run, one line per scenario:")
        for ln in lines1:
            if ln.startswith(("PASS", "FAIL")) or ln.startswith("      "):
                print(f"  {ln}")
        print()
        print(f"{'run':28s} {'wall s':>8s}  exit  suite summary")
        rows = [("catalogue cold", cold, rc1, lines1)]
        rows += [(f"catalogue warm {i + 1} (cache)", *w) for i, w in enumerate(warms)]
        rows += [("ci subset cold (--tags ci)", ci, rc3, lines3)]
        for what, wall, rc, lines in rows:
            print(f"{what:28s} {wall:8.1f}  {rc:4d}  {summary_of(lines)}")
        warm = statistics.median(w[0] for w in warms)
        print(f"\nload average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        print(f"warm (median of {len(warms)}) / cold = {warm:.1f} / {cold:.1f} s = "
              f"{warm / cold:.3f} ({100 * warm / cold:.1f} %; goal under 10 %)")
        print(f"ci subset cold {ci:.0f} s ({'under' if ci < 300 else 'OVER'} the 5-minute goal)")
        print("ci subset:", ", ".join(ln.split()[1] for ln in lines3
                                     if ln.startswith(("PASS", "FAIL"))))
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
