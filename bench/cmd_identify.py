"""``enginebench identify DATA -o MODEL.json --output afr[,torque] --inputs ...``: identify a model.

Runs :func:`identification.identify` (basis, delay tests, CVA, state order by AIC; §II-III of the
paper) on a recorded dataset and writes the innovations model as versioned JSON, atomically.
Prints a readable summary, or with ``--json`` the figures ``order``, ``delays``, ``aic`` (list of
``[order, value]``), ``selected_terms``, ``past_lag`` and ``innovation_covariance``.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from ._cmdutil import check_model_path, positive_int, sample_time_of, split_names
from .dataset import read_dataset
from .errors import BenchError

__all__ = ["NAME", "add_parser", "run", "ModelCommandError", "DEFAULT_INPUTS"]

NAME = "identify"
#: The seven inputs of Table I used for the afr model.
DEFAULT_INPUTS = "TPS,VIgnition,fpw,maf,map,rpm,SA"


class ModelCommandError(BenchError, ValueError):
    """A user mistake in ``identify`` / ``predict`` (bad option, data the model cannot use)."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``identify`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="identify an innovations model (CVA) from a dataset",
                              description="Nonlinear CVA identification: basis expansion, delay "
                              "tests, CVA between past and corrected future, state order by AIC.")
    p.add_argument("data", metavar="DATA", help="dataset (.csv or .parquet)")
    p.add_argument("-o", dest="model_path", metavar="MODEL.json", required=True,
                   help="model file to write")
    p.add_argument("--output", dest="outputs", default="afr", metavar="afr[,torque]",
                   help="output channel(s), comma-separated (default afr)")
    p.add_argument("--inputs", default=DEFAULT_INPUTS, metavar="NAMES",
                   help=f"input channels, comma-separated (default {DEFAULT_INPUTS})")
    p.add_argument("--basis", default="quadratic",
                   choices=["linear", "quadratic", "cubic", "cross", "auto"],
                   help="input basis (default quadratic, the paper's baseline)")
    p.add_argument("--criterion", default="aic", choices=["aic", "bic"])
    p.add_argument("--delays", default="auto", choices=["auto", "none"],
                   help="estimate delays by LR tests, or remove none")
    p.add_argument("--max-order", type=positive_int, default=30, metavar="N")
    p.add_argument("--past-lag", type=positive_int, default=None, metavar="L",
                   help="CVA past lag (default: by AIC of ARX fits)")
    p.add_argument("--alpha", type=float, default=0.01, help="level of the delay tests")
    p.add_argument("--selection-budget", type=positive_int, default=None, metavar="N",
                   help="most subset regressions of the --basis auto term selection "
                   "(default: identification.SELECTION_BUDGET; exact when not reached)")
    p.add_argument("--refine", default="auto", choices=["auto", "pem", "none"],
                   help="prediction-error refinement of the CVA model (one output): 'auto' when "
                   "an input is fed back from the output without excitation, 'pem' always")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``identify`` with parsed ``args``."""
    from identification import IdentificationError, IdentificationWarning, identify

    model_path = check_model_path(Path(args.model_path), ModelCommandError)
    outputs = split_names(args.outputs, "--output", ModelCommandError)
    inputs = split_names(args.inputs, "--inputs", ModelCommandError)
    if set(outputs) & set(inputs):
        raise ModelCommandError(f"channel(s) {sorted(set(outputs) & set(inputs))} given both as "
                                "output and input")
    ds = read_dataset(args.data)
    missing = [c for c in outputs + inputs if c not in ds.channels]
    if missing:
        raise ModelCommandError(f"{args.data}: no channel(s) {missing}; channels: "
                                f"{', '.join(ds.channels)}")
    data = {c: ds.column(c) for c in outputs + inputs}
    budget = {} if args.selection_budget is None else {"selection_budget": args.selection_budget}
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentificationWarning)
            res = identify(data, output_names=outputs, input_names=inputs, basis=args.basis,
                           criterion=args.criterion, delays=args.delays,
                           max_order=args.max_order, past_lag=args.past_lag, alpha=args.alpha,
                           sample_time=sample_time_of(ds), refine=args.refine, **budget)
        res.model.save(model_path)
    except IdentificationError as exc:
        raise ModelCommandError(f"{args.data}: {exc}") from None
    # the package's warnings (collinear terms) as one line each, like the CLI's errors
    for w in caught:
        if issubclass(w.category, IdentificationWarning):
            print(f"enginebench: warning: {' '.join(str(w.message).split())}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    if args.json:
        out = res.to_json_dict()
        out["model_file"] = str(model_path)
        print(json.dumps(out, indent=1, allow_nan=False))
    else:
        print(res.summary())
        print(f"\nwrote {model_path}")
    return 0
