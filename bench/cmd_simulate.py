"""``enginebench simulate SCENARIO.yaml -o OUT [--progress] [--seed N]``: write one dataset.

Also the CLI's default job: with no arguments, simulate the embedded default scenario into
``enginebench-out/default.csv``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from .dataset import FORMATS, check_output_path
from .errors import FmuBuildError, OutputError
from .scenario import SCENARIO_SCHEMA, Scenario, default_scenario, load_scenario
from .schema import Section

__all__ = ["NAME", "add_parser", "run", "default_job", "DEFAULT_OUTPUT_DIR"]

NAME = "simulate"
DEFAULT_OUTPUT_DIR = Path("enginebench-out")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``simulate`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="simulate a scenario and write its dataset",
                              description="Co-simulate the engine and ECU FMUs for a scenario "
                              f"and write the dataset ({', '.join(FORMATS)} by extension).")
    p.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file")
    p.add_argument("-o", "--output", metavar="OUT",
                   help=f"dataset path (default {DEFAULT_OUTPUT_DIR}/<name>.csv)")
    p.add_argument("--seed", type=int, metavar="N", help="override the scenario seed")
    p.add_argument("--progress", action="store_true", help="progress bar (on a terminal)")
    p.set_defaults(run=run)
    return p


def _simulate(scenario: Scenario, output: Path | None, progress: bool) -> int:
    import fmus

    from .cosim import simulate

    default = output is None
    if output is None:
        output = DEFAULT_OUTPUT_DIR / f"{scenario.name}.csv"
        # the directory is made only once there is data to write (nothing left on failure)
        if not output.parent.is_dir() and not os.access(".", os.W_OK | os.X_OK):
            raise OutputError(f"{output}: the current directory is not writable")
    else:
        output = check_output_path(output)
    try:
        engine, ecu = fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu")
    except fmus.FmuBuildError as exc:
        raise FmuBuildError(f"cannot build the FMUs: {exc}") from None
    data = simulate(scenario, engine_fmu=engine, ecu_fmu=ecu, progress=progress,
                    command=shlex.join(["enginebench", *sys.argv[1:]]))
    if default:
        try:
            output.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{output.parent}: cannot create the output directory: "
                              f"{exc.strerror or exc}") from None
    data.write(output)
    print(f"wrote {output} ({data.n_samples} samples x {len(data.channels)} channels, "
          f"scenario {scenario.name!r}, seed {scenario.seed})")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``simulate`` with parsed ``args``."""
    scenario = load_scenario(args.scenario, schema=args.schema)
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    return _simulate(scenario, Path(args.output) if args.output else None, args.progress)


def default_job(schema: Section = SCENARIO_SCHEMA) -> int:
    """The CLI with no arguments: the embedded default scenario to ``enginebench-out/``."""
    return _simulate(default_scenario(schema=schema), None, sys.stderr.isatty())
