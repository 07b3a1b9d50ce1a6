"""``enginebench run PATH... [-k PATTERN] [--tags ci] [--jobs N] [--out DIR] [--junit FILE]
[--json FILE] [--report DIR] [--executor local|dask] [--scheduler ADDR] [--no-cache] [--progress]``:
scenario files as virtual tests.

Per scenario (per sweep point): simulate, identify the baseline (or reuse it from the cache),
monitor, check the ``expect:`` section; one line each as it finishes (in the order given), the
failed checks with measured and expected values, and a summary.  Exit 0 when every expectation
holds, 1 when any fails, 2 on a usage or input error (before anything runs: every file is loaded
and checked first).  ``--report DIR`` writes the HTML report (``DIR/index.html``, a page per
scenario with the paper's figures, ``DIR/report.json``; :mod:`bench.report`).  Also the main
job: ``enginebench`` with no arguments runs the embedded default suite (:func:`default_suite`)
and writes its report to ``enginebench-out/report/``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import sys
import tempfile
from importlib import resources
from pathlib import Path

from ._cmdutil import positive_int
from .dataset import check_writable
from .errors import BenchError, OutputError

__all__ = ["NAME", "add_parser", "run", "default_suite", "DEFAULT_OUT", "DEFAULT_SUITE",
           "DEFAULT_REPORT"]

NAME = "run"
DEFAULT_OUT = Path("enginebench-out")
#: Where the main job writes its report.
DEFAULT_REPORT = DEFAULT_OUT / "report"
#: The embedded default suite (package data), run by ``enginebench`` with no arguments.
DEFAULT_SUITE = "suites/default"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``run`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="run scenario files as virtual tests",
                              description="Simulate, identify the baseline, monitor and check "
                              "each scenario's expectations; exit 1 when any fails.")
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="scenario files or directories (searched for *.yaml)")
    p.add_argument("-k", dest="pattern", metavar="PATTERN",
                   help="only scenarios whose name contains PATTERN (or matches the glob)")
    p.add_argument("--tags", metavar="TAG[,TAG]",
                   help="only scenarios carrying every one of these tags")
    p.add_argument("--jobs", type=positive_int, default=None, metavar="N",
                   help=f"worker processes (default the core count, {os.cpu_count() or 1})")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help=f"outputs and cache (default {DEFAULT_OUT}/)")
    p.add_argument("--junit", type=Path, metavar="FILE", help="also write JUnit XML")
    p.add_argument("--json", dest="json_path", type=Path, metavar="FILE",
                   help="also write the whole summary as JSON")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="where the runs go: local worker processes (default) or dask.distributed "
                   "(a LocalCluster of --jobs workers on 127.0.0.1, or --scheduler)")
    p.add_argument("--scheduler", metavar="ADDR", default=None,
                   help="a dask scheduler (tcp://host:8786) for --executor dask; its workers must "
                   "see the scenario files and --out at the same paths")
    p.add_argument("--report", type=Path, metavar="DIR", default=None,
                   help="also write the HTML report: DIR/index.html (the suite table), a page per "
                   "scenario with the paper's figures, DIR/report.json with every number shown")
    p.add_argument("--progress", action="store_true",
                   help="progress of each simulation on stderr (a bar on a terminal, a line every "
                   "10 s otherwise)")
    p.add_argument("--no-cache", action="store_true",
                   help="compute everything afresh (a temporary cache, removed afterwards)")
    p.set_defaults(run=run)
    return p


def _load(paths: list[str], pattern: str | None, tags: list[str] | None) -> list:
    from .suite.load import discover, load_runs
    from .suite.runner import select

    runs = [r for f in discover(paths) for r in load_runs(f)]
    chosen = select(runs, pattern=pattern, tags=tags)
    if not chosen:
        what = " and ".join(x for x in (f"-k {pattern!r}" if pattern else "",
                                        f"--tags {','.join(tags)}" if tags else "") if x)
        raise BenchError(f"no scenario matches {what} (of {len(runs)} in "
                         f"{', '.join(paths)})")
    return chosen


def _execute(runs: list, out: Path, jobs: int, *, no_cache: bool, junit: Path | None,
             json_path: Path | None, progress: bool = False, report: Path | None = None,
             executor: str = "local", scheduler: str | None = None) -> int:
    from .suite.checks import check_applicable
    from .suite.junit import write_junit
    from .suite.runner import check_unique, prepare_out, run_suite

    for r in runs:
        check_applicable(r)  # every input error before anything runs
    check_unique(runs)
    if executor != "local" or scheduler is not None:
        from .distributed import preflight

        preflight(executor, scheduler, jobs)  # dask missing, an unreachable scheduler
    files = [p for p in (junit, json_path) if p is not None]
    inside = [p for p in files if p.resolve().is_relative_to(out.resolve())]
    for p in files:
        if p not in inside:
            check_writable(p, OutputError)
    prepare_out(out)  # a --junit or --json file inside it is checked once it exists
    for p in inside:
        p.parent.mkdir(parents=True, exist_ok=True)
        check_writable(p, OutputError)
    if report is not None:
        from .report.write import check_report_dir

        check_report_dir(report)
    tmp_cache = tempfile.mkdtemp(prefix="enginebench-cache-") if no_cache else None

    def show(res) -> None:
        print(res.line(), flush=True)
        for c in res.failures:
            print(f"      {c.message}", flush=True)

    try:
        suite = run_suite(runs, out_dir=out, cache_dir=tmp_cache, jobs=jobs, on_result=show,
                          progress=progress, report=report is not None, executor=executor,
                          scheduler=scheduler)
        if report is not None:
            from .suite.runner import DEFAULT_CACHE
            from .report.write import write_report

            index = write_report(suite.runs, runs, report, suite=suite,
                                 cache_dir=tmp_cache or out / DEFAULT_CACHE,
                                 command=shlex.join(["enginebench", *sys.argv[1:]]))
    finally:
        if tmp_cache is not None:
            shutil.rmtree(tmp_cache, ignore_errors=True)
    print(suite.summary())
    print(f"outputs in {out}/<scenario>/ (summary.json, model.json, data, scores); "
          f"suite summary {out / 'summary.json'}")
    if junit is not None:
        print(f"wrote {write_junit(suite, junit)}")
    if json_path is not None:
        from .suite.runner import _write_json

        _write_json(json_path, suite.to_json_dict())
        print(f"wrote {json_path}")
    if report is not None:
        print(f"report {index} (open it in a browser; every number in "
              f"{index.parent / 'report.json'})")
    return 0 if suite.passed else 1


def run(args: argparse.Namespace) -> int:
    """Run ``run`` with parsed ``args``."""
    tags = [t.strip() for t in args.tags.split(",")] if args.tags else None
    if tags is not None and any(not t for t in tags):
        raise BenchError(f"--tags: expected comma-separated tags; got {args.tags!r}")
    runs = _load(args.paths, args.pattern, tags)
    jobs = args.jobs or (os.cpu_count() or 1)
    return _execute(runs, args.out, jobs, no_cache=args.no_cache, junit=args.junit,
                    json_path=args.json_path, progress=args.progress, report=args.report,
                    executor=args.executor, scheduler=args.scheduler)


def default_suite() -> int:
    """The main job: the embedded default suite into ``enginebench-out/``, its report into
    ``enginebench-out/report/``."""
    suite_dir = resources.files("bench") / DEFAULT_SUITE
    if not os.access(".", os.W_OK | os.X_OK) and not DEFAULT_OUT.is_dir():
        raise OutputError(f"{DEFAULT_OUT}: the current directory is not writable")
    try:
        DEFAULT_OUT.mkdir(exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{DEFAULT_OUT}: cannot create the output directory: "
                          f"{exc.strerror or exc}") from None
    runs = _load([str(suite_dir)], None, None)
    print(f"enginebench {len(runs)} scenario(s) of the default suite ({suite_dir})",
          file=sys.stderr)
    return _execute(runs, DEFAULT_OUT, os.cpu_count() or 1, no_cache=False, junit=None,
                    json_path=None, report=DEFAULT_REPORT)
