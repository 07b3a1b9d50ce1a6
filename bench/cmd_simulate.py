"""``enginebench simulate SCENARIO.yaml -o OUT [--progress] [--seed N] [--json] [--monitor-fmu FMU]``.

The file is read as a whole scenario file (``extends:``, test sections; a ``sweep:`` must give
one run): the dataset is what ``enginebench run`` would simulate for it.  Without ``-o`` it goes
to ``enginebench-out/<name>.csv``; ``-o run.mf4`` writes ASAM MDF4 (needs asammdf) with each
channel's unit from the FMUs' model descriptions and the metadata in the header comment.
``--monitor-fmu monitor.fmu`` (from ``enginebench export MODEL --monitor``) steps that FMU in
the master loop beside the engine and ECU and records its outputs (``W_U``, ``W_U[<fault>]``,
``alarm``, ``valid``) as channels (:class:`bench.monitor_tap.MonitorTap`); ``--monitor-set
threshold=30`` sets its parameters.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import sys
from pathlib import Path

from .dataset import FORMATS, check_output_path
from .errors import FmuBuildError, OutputError, ScenarioError
from .scenario import Scenario

__all__ = ["NAME", "add_parser", "run", "DEFAULT_OUTPUT_DIR", "LARGE_CSV_BYTES",
           "estimated_csv_bytes"]

NAME = "simulate"
DEFAULT_OUTPUT_DIR = Path("enginebench-out")
#: A CSV dataset estimated above this size gets a warning before the simulation starts.
LARGE_CSV_BYTES = 200_000_000
# Bytes per value of the CSV writer (``repr`` of the float and a separator): measured 15.3 on the
# 5,000,000-sample identification run (1.3 GB, 17 channels), 14.9 on a 3 s constant point.
_CSV_BYTES_PER_VALUE = 16


def estimated_csv_bytes(samples: int, n_channels: int) -> int:
    """Estimated size of a CSV dataset [bytes]: ``16 samples n_channels`` (metadata aside)."""
    return _CSV_BYTES_PER_VALUE * samples * n_channels


def _warn_large_csv(output: Path, samples: int, n_channels: int) -> None:
    """One warning line before a long simulation whose CSV output will be large."""
    size = estimated_csv_bytes(samples, n_channels)
    if output.suffix.lower() != ".csv" or size <= LARGE_CSV_BYTES:
        return
    shown = f"{size / 1e9:.1f} GB" if size >= 1e9 else f"{size / 1e6:.0f} MB"
    print(f"enginebench: warning: {output} will be about {shown} of CSV ({samples} samples x "
          f"{n_channels} channels); a .parquet output (-o {output.with_suffix('.parquet')}) is "
          "binary, smaller and faster to read", file=sys.stderr)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``simulate`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="simulate a scenario and write its dataset",
                              description="Co-simulate the engine and ECU FMUs for a scenario "
                              f"and write the dataset ({', '.join(FORMATS)} by extension).")
    p.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file")
    p.add_argument("-o", "--output", metavar="OUT",
                   help=f"dataset path (default {DEFAULT_OUTPUT_DIR}/<name>.csv)")
    p.add_argument("--seed", type=int, metavar="N", help="override the scenario seed")
    p.add_argument("--progress", action="store_true",
                   help="progress bar on a terminal, a line every 10 s otherwise")
    p.add_argument("--json", action="store_true",
                   help="print what was written as JSON instead of the 'wrote' line")
    p.add_argument("--monitor-fmu", metavar="FMU", type=Path, default=None,
                   help="a monitor FMU (enginebench export MODEL --monitor) stepped every sample "
                        "in the loop; its outputs are recorded as channels")
    p.add_argument("--monitor-set", metavar="NAME=VALUE", action="append", default=[],
                   type=_parameter, help="a parameter of the monitor FMU (threshold=30, "
                                         "burn_in=200); repeatable")
    p.set_defaults(run=run)
    return p


def _parameter(text: str) -> tuple[str, float | int]:
    """``NAME=VALUE`` of ``--monitor-set`` (an int when it reads as one, else a float)."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE; got {text!r}")
    try:
        number: float | int = int(value)
    except ValueError:
        try:
            number = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name.strip()}: expected a number; got "
                                             f"{value!r}") from None
    return name.strip(), number


def _simulate(scenario: Scenario, output: Path | None, progress: bool, *,
              as_json: bool = False, monitor_fmu: Path | None = None,
              monitor_parameters: dict[str, float | int] | None = None) -> int:
    import fmus

    from .cosim import CHANNELS, channel_units, simulate

    default = output is None
    if output is None:
        output = DEFAULT_OUTPUT_DIR / f"{scenario.name}.csv"
        # the directory is made only once there is data to write (nothing left on failure)
        if not output.parent.is_dir() and not os.access(".", os.W_OK | os.X_OK):
            raise OutputError(f"{output}: the current directory is not writable")
    else:
        output = check_output_path(output)
    _warn_large_csv(output, scenario.samples, len(CHANNELS))
    try:
        engine, ecu = fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu")
    except FmuBuildError as exc:
        raise FmuBuildError(f"cannot build the FMUs: {exc}") from None  # the same class, context added
    command = shlex.join(["enginebench", *sys.argv[1:]])
    with contextlib.ExitStack() as stack:
        tap = None
        if monitor_fmu is not None:
            from .monitor_tap import MonitorTap

            if not monitor_fmu.is_file():
                raise OutputError(f"--monitor-fmu {monitor_fmu}: no such file")
            tap = stack.enter_context(MonitorTap(monitor_fmu, monitor_parameters))
        data = simulate(scenario, engine_fmu=engine, ecu_fmu=ecu, progress=progress,
                        command=command, monitor=tap)
    if default:
        try:
            output.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{output.parent}: cannot create the output directory: "
                              f"{exc.strerror or exc}") from None
    # MDF4 channels carry their units (the FMUs' modelDescription); CSV and Parquet have none
    units = (channel_units(engine, ecu, data.channels) if output.suffix.lower() == ".mf4"
             else None)
    data.write(output, units=units)
    if as_json:
        print(json.dumps({"output": str(output), "samples": data.n_samples,
                          "channels": list(data.channels), "sample_time": scenario.sample_time,
                          "scenario": scenario.name, "seed": scenario.seed,
                          "noise_seed": data.metadata["noise_seed"],
                          "fmu_sha256": dict(data.metadata["fmu_sha256"])}, indent=1))
        return 0
    print(f"wrote {output} ({data.n_samples} samples x {len(data.channels)} channels, "
          f"scenario {scenario.name!r}, seed {scenario.seed})")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``simulate`` with parsed ``args``."""
    from .suite.load import load_runs

    runs = load_runs(args.scenario)  # a whole scenario file: extends, sweep and test sections
    if len(runs) != 1:
        raise ScenarioError(f"has a sweep of {len(runs)} runs ({runs[0].name}, ...); simulate "
                            "writes one dataset: run them with 'enginebench run'",
                            path=str(args.scenario), field="sweep")
    scenario = runs[0].scenario
    if args.monitor_set and args.monitor_fmu is None:
        raise OutputError("--monitor-set sets parameters of the --monitor-fmu; no --monitor-fmu "
                          "was given")
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    return _simulate(scenario, Path(args.output) if args.output else None, args.progress,
                     as_json=args.json, monitor_fmu=args.monitor_fmu,
                     monitor_parameters=dict(args.monitor_set))
