"""``enginebench validate SCENARIO --runs N [--jobs N] [--executor local|dask] [--scheduler ADDR]
[--out DIR] [--json FILE] [--report DIR] [--model FILE] [--fixed-n N] [--surrogate model|fmu]
[--progress]``.

The seeded Monte Carlo of one scenario over sensor-noise seeds, excitation fixed
(:func:`bench.validate.validate`): ``W_U`` at a fixed N against ``chi2(d)`` under H0 and
``ncx2(d, N delta_s)`` under the fault (KS), the false-alarm rate against alpha, the detection
probability at the theory's least N against its power, the detection times, the slope against
``delta_s`` and the paper's empirical rule.  Prints the comparisons and writes every number to
``DIR/validate/<scenario>.json`` (and ``--json FILE``).  Exit 0, or 2 on a usage or input error
(before anything is written).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ._cmdutil import positive_int
from .dataset import atomic_write, check_writable
from .errors import OutputError

__all__ = ["NAME", "add_parser", "run"]

NAME = "validate"
DEFAULT_OUT = Path("enginebench-out")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``validate`` on the CLI's subparsers."""
    from .validate import EXECUTORS, SURROGATE_BACKENDS

    p = subparsers.add_parser(NAME, help="Monte Carlo of a scenario against the detection theory",
                              description="Replicate one scenario over sensor-noise seeds "
                              "(excitation fixed, baseline model fixed) and compare W_U, the "
                              "false-alarm rate and the detection times with the chi-square "
                              "theory.")
    p.add_argument("scenario", metavar="SCENARIO", type=Path, help="one scenario file")
    p.add_argument("--runs", type=positive_int, required=True, metavar="N",
                   help="replications (noise seeds)")
    p.add_argument("--jobs", type=positive_int, default=None, metavar="N",
                   help=f"worker processes (default the core count, {os.cpu_count() or 1})")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local processes (default) or dask.distributed")
    p.add_argument("--scheduler", metavar="ADDR", default=None,
                   help="a dask scheduler (tcp://host:8786); default a LocalCluster on "
                   "127.0.0.1")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help=f"the cache (DIR/cache, shared with `run`) and DIR/validate/ (default "
                   f"{DEFAULT_OUT}/)")
    p.add_argument("--json", dest="json_path", type=Path, metavar="FILE",
                   help="also write the JSON here")
    p.add_argument("--model", type=Path, metavar="FILE", default=None,
                   help="the baseline model file (default the scenario's baseline)")
    p.add_argument("--fixed-n", type=positive_int, metavar="N", default=None,
                   help="the N of the KS tests (default the theory's least N)")
    p.add_argument("--surrogate", choices=SURROGATE_BACKENDS, default="model",
                   help="how a surrogate plant simulates the model: its own simulation "
                   "(default) or the model exported as an FMU")
    p.add_argument("--report", type=Path, metavar="DIR", default=None,
                   help="also write DIR/validate-<scenario>.html: the comparisons' table, the QQ "
                   "plots against the (noncentral) chi-square and the detection-time "
                   "distribution against the theory")
    p.add_argument("--progress", action="store_true", help="replications done, on stderr")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``validate`` with parsed ``args``."""
    from .suite.runner import DEFAULT_CACHE, prepare_out
    from .validate import validate

    if not args.scenario.is_file():
        raise OutputError(f"{args.scenario}: no such scenario file")
    if args.model is not None and not args.model.is_file():
        raise OutputError(f"--model {args.model}: no such file")
    if args.json_path is not None and not args.json_path.resolve().is_relative_to(
            args.out.resolve()):
        check_writable(args.json_path, OutputError)
    prepare_out(args.out)
    if args.report is not None:
        from .report.write import check_report_dir

        check_report_dir(args.report)
    target = args.out / "validate" / f"{args.scenario.stem}.json"
    jobs = args.jobs or (os.cpu_count() or 1)

    def tick(n: int) -> None:
        if args.progress:
            print(f"validate: {n} / {args.runs}", file=sys.stderr, flush=True)

    res = validate(args.scenario, runs=args.runs, jobs=jobs, executor=args.executor,
                   scheduler=args.scheduler, cache_dir=args.out / DEFAULT_CACHE,
                   fixed_n=args.fixed_n, model_path=args.model,
                   surrogate_backend=args.surrogate, on_done=tick)
    text = json.dumps(res.to_json_dict(), indent=1, allow_nan=False)
    written = []
    for path in (target, args.json_path):
        if path is None:
            continue
        atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"),
                     make_parent=True)
        written.append(str(path))
    if args.report is not None:
        from .validate.report import write_validation_report

        written.append(str(write_validation_report(res.to_json_dict(), args.report,
                                                   args.scenario.stem)))
    print(res.summary())
    print(f"wrote {', '.join(written)}")
    return 0
