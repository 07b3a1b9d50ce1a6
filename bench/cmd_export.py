"""``enginebench export MODEL.json -o MODEL.fmu [--monitor --fault NAME:KIND:CHANNEL ...]``.

Writes an identified model as an FMI 2.0 co-simulation FMU (binary for linux64 and its C
sources): by default the innovations model itself (:func:`bench.export.build_model_fmu`: the
input channels in, the outputs out, seeded innovations ``N(0, R)``, fault inputs
``bias_<output>``, ``gain_<channel>``, ``bias_<channel>``), with ``--monitor`` the streaming
score monitor of the given faults (:func:`bench.export.build_monitor_fmu`: the measured outputs
and input channels in, ``W_U``, ``W_U[NAME]``, ``alarm`` and ``valid`` out, parameters
``threshold`` and ``burn_in``).  The communication step is the model's sample time.  The file
is written atomically; a bad model file, option or output path is a one-line error (exit 2) and
leaves no file.  Examples::

    enginebench export model.json -o model.fmu
    enginebench export model.json --monitor --fault bias:output_bias:afr \\
        --fault clog:input_gain:fpw --threshold 40 -o monitor.fmu
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ._cmdutil import load_model, nonnegative_int, probability
from .dataset import check_writable
from .errors import ModelCommandError

__all__ = ["NAME", "add_parser", "run"]

NAME = "export"


def _threshold(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0; got {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0; got {text.strip()}")
    return v


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``export`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="write a model (or its monitor) as an FMI 2.0 CS FMU",
                              description="Generate, compile and pack an FMI 2.0 co-simulation "
                              "FMU (binary and sources) of an identified model, or with "
                              "--monitor of its streaming score-statistic monitor.")
    p.add_argument("model", metavar="MODEL.json", help="model written by 'enginebench identify'")
    p.add_argument("-o", dest="out", metavar="OUT.fmu", required=True, help="FMU to write")
    p.add_argument("--monitor", action="store_true",
                   help="export the streaming monitor of the --fault parameters instead")
    p.add_argument("--fault", action="append", default=[], metavar="NAME:KIND:CHANNEL",
                   help="(--monitor) fault parameter, repeatable; KIND is output_bias, "
                   "input_bias or input_gain")
    p.add_argument("--threshold", type=_threshold, metavar="H",
                   help="(--monitor) start value of the alarm threshold (default the "
                   "chi-square level at --alpha)")
    p.add_argument("--alpha", type=probability, default=0.01,
                   help="(--monitor) level of the default threshold (default 0.01)")
    p.add_argument("--burn-in", type=nonnegative_int, metavar="N",
                   help="(--monitor) start value of burn_in (default the batch monitor's)")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``export`` with parsed ``args``."""
    from monitoring import MonitoringError, parse_fault

    from .export import ExportError, build_model_fmu, build_monitor_fmu

    out = Path(args.out)
    if out.suffix.lower() != ".fmu":
        raise ModelCommandError(f"{out}: the output file must end in .fmu")
    check_writable(out, ModelCommandError)
    if not args.monitor and (args.fault or args.threshold is not None or args.burn_in is not None):
        raise ModelCommandError("--fault, --threshold and --burn-in need --monitor")
    if args.monitor and not args.fault:
        raise ModelCommandError("--monitor needs at least one --fault NAME:KIND:CHANNEL")
    model = load_model(args.model, ModelCommandError)
    try:
        if args.monitor:
            try:
                faults = [parse_fault(s) for s in args.fault]
            except MonitoringError as exc:
                raise ModelCommandError(str(exc)) from None
            path = build_monitor_fmu(model, faults, out, threshold=args.threshold,
                                     burn_in=args.burn_in, alpha=args.alpha)
            what = f"monitor of {', '.join(f.description for f in faults)}"
        else:
            path = build_model_fmu(model, out)
            what = (f"innovations model: inputs {', '.join(model.input_channels)}; outputs "
                    f"{', '.join(model.output_names)}")
    except ExportError as exc:
        raise ModelCommandError(f"{args.model}: {exc}") from None
    print(f"wrote {path} (FMI 2.0 co-simulation, step {model.sample_time!r} s; {what})")
    return 0
