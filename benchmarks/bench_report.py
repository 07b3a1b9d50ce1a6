"""What the HTML report adds to ``enginebench run`` (run: python benchmarks/bench_report.py).

Timed runs of ``enginebench run scenarios/`` (each a fresh interpreter, ``--jobs`` worker
processes, default 2), all on one output directory:

1. *cold*: the catalogue into a fresh cache, without a report (every scenario simulated,
   identified and monitored);
2. *warm*: the same again, ``--warm-repeats`` times (default 3): everything from the cache;
3. *report, first*: the same with ``--report DIR``: the measurements come from the cache, the
   figures are drawn (and cached);
4. *report, warm*: the same again, ``--warm-repeats`` times: the figures come from the cache too.

It prints each run's wall seconds and the figure the issue sets: the median warm run with the
report against the median warm run without it (goal: under 20 % more), plus the report's size
and the figures drawn in the first report run.  Exit status 1 when any run fails.

Recorded output: benchmarks/bench_report.out.txt.

Run:  python benchmarks/bench_report.py [--jobs N] [--warm-repeats K] [--scenarios DIR] [--keep DIR]
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_suite import catalogue_setup, enginebench_run, summary_of  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    args, scen, base = catalogue_setup(
        argv, __doc__.splitlines()[0], "bench_report-",
        "warm runs of each kind (default 3; the median is the figure)")
    out, rep = base / "catalogue", base / "catalogue" / "report"
    shutil.rmtree(out, ignore_errors=True)
    k = max(1, args.warm_repeats)
    try:
        rows = [("cold, no report", *enginebench_run([scen], out, args.jobs, [], base))]
        rows += [(f"warm {i + 1}, no report", *enginebench_run([scen], out, args.jobs, [], base))
                 for i in range(k)]
        rows += [("report, first (draws)",
                  *enginebench_run([scen], out, args.jobs, ["--report", str(rep)], base))]
        rows += [(f"report, warm {i + 1}",
                  *enginebench_run([scen], out, args.jobs, ["--report", str(rep)], base))
                 for i in range(k)]
        status = int(any(rc != 0 for _, _, rc, _ in rows))
        print(f"{'run':26s} {'wall s':>8s}  exit  suite summary")
        for what, wall, rc, lines in rows:
            print(f"{what:26s} {wall:8.2f}  {rc:4d}  {summary_of(lines)}")
        warm = statistics.median(w for what, w, _, _ in rows if what.startswith("warm"))
        warm_rep = statistics.median(w for what, w, _, _ in rows
                                     if what.startswith("report, warm"))
        first = next(w for what, w, _, _ in rows if what.startswith("report, first"))
        files = list(rep.iterdir())
        size = sum(p.stat().st_size for p in files)
        report = json.loads((rep / "report.json").read_text(encoding="utf-8"))
        n_fig = sum(len(r["figures"]) for r in report["runs"]) + sum(
            len(g["figures"]) for g in report["groups"])
        print(f"\nload average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        print(f"report: {len(files)} files, {size / 1e6:.1f} MB, {n_fig} figures "
              f"({len(report['runs'])} pages, {len(report['groups'])} cross-scenario groups)")
        print(f"first report run (draws every figure on cached measurements): {first:.1f} s "
              f"= warm + {first - warm:.1f} s")
        extra = warm_rep / warm - 1
        print(f"warm with report / warm without (medians of {k}) = {warm_rep:.2f} / {warm:.2f} s"
              f" = +{100 * extra:.1f} % ({'under' if extra < 0.2 else 'OVER'} the 20 % goal)")
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
