"""``enginebench identify DATA -o MODEL.json --output afr[,torque] --inputs ...``: identify a model.

Runs :func:`identification.identify` (basis, delay tests, CVA, state order by AIC; §II-III of the
paper) on a recorded dataset and writes the innovations model as versioned JSON, atomically.
Prints a readable summary and the one-step-ahead fit on the identification data, or with
``--json`` the figures ``order``, ``delays``, ``criterion_curve`` (list of ``[order, value]``
of the ``criterion``, AIC or BIC; also under the older key ``aic``),
``selected_terms``, ``past_lag``, ``innovation_covariance``, ``fit_percent`` (per output) and
``constant_inputs`` (and ``delay_schedule`` with ``--delay-schedule``).

``--delay-schedule 120/rpm,1/maf [--schedule-inputs fpw|all] [--schedule-max-delay 60]`` gives
some inputs a variable delay ``v(t) = c_1 f_1 + ... + c_k f_k`` samples (clipped to
``[0, max]``), linear in features ``f_k`` written as expressions over the inputs
(:mod:`identification._schedule`); the coefficients are estimated with standard errors and an LR
test against a constant delay, printed in the summary.  The model file is then version 2.

Input channels that are constant over the data (a held operating point) are left out with a
warning; a constant output, or no input left, is an error.  Inputs whose delay tests find no
effect get the largest delay tested and stay in the model: a note on stderr names them.
The fit is ``enginebench predict``'s, ``100 (1 - ||y - y_hat|| / ||y - mean y||)`` over all
samples with ``y_hat`` the model's one-step-ahead prediction from a zero state.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._cmdutil import (
    add_recording_options,
    check_model_path,
    check_time_steps,
    positive_float,
    positive_int,
    read_data,
    require_samples,
    sample_time_of,
    split_names,
)
from .dataset import Dataset
from .errors import ModelCommandError

if TYPE_CHECKING:
    from identification import IdentificationResult

__all__ = ["NAME", "add_parser", "run", "ModelCommandError", "DEFAULT_INPUTS", "SELECTION_BUDGET",
           "SCHEDULE_MAX_DELAY"]

NAME = "identify"
#: The seven inputs of Table I used for the afr model.
DEFAULT_INPUTS = "TPS,VIgnition,fpw,maf,map,rpm,SA"
#: :data:`identification.SELECTION_BUDGET` (the default of ``--selection-budget``), repeated for
#: the help text because importing the identification package takes about a second, too long
#: for every start of the CLI; tests/bench/test_cli_identify_scenario_defects.py checks the two
#: agree.
SELECTION_BUDGET = 20_000
#: :data:`identification._schedule_fit.DEFAULT_SCHEDULE_MAX` (the default of
#: ``--schedule-max-delay``), repeated for the same reason; tests/bench/test_cli_delay_schedule.py
#: checks the two agree.
SCHEDULE_MAX_DELAY = 60


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``identify`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="identify an innovations model (CVA) from a dataset",
                              description="Nonlinear CVA identification: basis expansion, delay "
                              "tests, CVA between past and corrected future, state order by AIC.")
    p.add_argument("data", metavar="DATA", help="dataset (.csv, .parquet, .mf4) or a recording "
                   "from elsewhere (text, Parquet, MDF4/MDF3)")
    p.add_argument("-o", dest="model_path", metavar="MODEL.json", required=True,
                   help="model file to write")
    p.add_argument("--output", dest="outputs", default="afr", metavar="afr[,torque]",
                   help="output channel(s), comma-separated (default afr)")
    p.add_argument("--inputs", default=DEFAULT_INPUTS, metavar="NAMES",
                   help=f"input channels, comma-separated (default {DEFAULT_INPUTS})")
    p.add_argument("--basis", default="quadratic",
                   choices=["linear", "quadratic", "cubic", "cross", "auto"],
                   help="input basis (default quadratic, the paper's baseline)")
    p.add_argument("--terms", default=None, metavar="TERM,TERM,...",
                   help="extra basis terms over the inputs, added to --basis: expressions with "
                   "+ - * / ^ numbers, log, exp, sqrt, e.g. 'maf/fpw,log(maf)'")
    p.add_argument("--criterion", default="aic", choices=["aic", "bic"],
                   help="information criterion for the state order, the past lag and the "
                   "--basis auto term selection (default aic)")
    p.add_argument("--delays", default="auto", choices=["auto", "none"],
                   help="estimate delays by LR tests, or remove none (default auto)")
    p.add_argument("--max-order", type=positive_int, default=30, metavar="N",
                   help="largest state order scored (default 30; capped by what the data "
                   "support)")
    p.add_argument("--past-lag", type=positive_int, default=None, metavar="L",
                   help="CVA past lag (default: by AIC of ARX fits; with --focus simulation "
                   "and one output, that lag or one of its halvings, by the simulation "
                   "criterion)")
    p.add_argument("--alpha", type=float, default=0.01,
                   help="level of the delay tests of one input (default 0.01)")
    p.add_argument("--selection-budget", type=positive_int, default=None, metavar="N",
                   help="most subset regressions of the --basis auto term selection "
                   f"(default {SELECTION_BUDGET:,}; exact when not reached)")
    p.add_argument("--refine", default="auto", choices=["auto", "pem", "none"],
                   help="prediction-error refinement of the CVA model (one output): 'auto' when "
                   "an input is fed back from the output without excitation, 'pem' always")
    p.add_argument("--focus", default="prediction", choices=["prediction", "simulation"],
                   help="what G is fitted for: the one-step predictor (default; what the monitor "
                   "scores) or the simulation, by least squares on the simulation error given "
                   "CVA's Phi and H, the order by the simulation error's AIC (--criterion; "
                   "with one output a fresh record's, start-up transient included, which "
                   "chooses the past lag too)")
    p.add_argument("--delay-schedule", default=None, metavar="FEATURE,FEATURE,...",
                   help="a variable delay of the --schedule-inputs, v(t) = c_1 f_1 + ... + c_k "
                   "f_k samples with the coefficients estimated: features as expressions over "
                   "the inputs, e.g. '120/rpm,1/maf'")
    p.add_argument("--schedule-inputs", default=None, metavar="NAMES|all",
                   help="the inputs --delay-schedule delays, comma-separated, or 'all' (default "
                   "all)")
    p.add_argument("--schedule-max-delay", type=positive_float, default=None, metavar="N",
                   help="clip of the scheduled delay v(t) in samples (default "
                   f"{SCHEDULE_MAX_DELAY})")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    add_recording_options(p)
    p.set_defaults(run=run)
    return p


def _held_values(ds: Dataset, names: list[str]) -> str:
    return ", ".join(f"{c} = {float(ds.column(c)[0]):.6g}" for c in names)


def _capped_note(res: IdentificationResult) -> str | None:
    """A note naming the inputs whose delay tests found no effect, and what became of them.

    Such an input gets the largest delay tested (``max_delay``) and, with a fixed basis, stays
    in the model: its own terms behind a delay block of ``max_delay - 1`` samples.
    """
    dt = res.delay_test
    if dt is None or not any(dt.capped):
        return None
    capped = [name for name, cap in zip(dt.names, dt.capped) if cap]
    terms = res.model.basis.terms
    kept = [c for c in capped if any(c in t.channels for t in terms)]
    dropped = [c for c in capped if c not in kept]
    # a channel the delay schedule's features read must stay among the inputs
    sch = res.model.delay_schedule
    read = [c for c in kept if sch is not None and c in sch.channels]
    free = [c for c in kept if c not in read]
    outputs = ", ".join(res.model.output_names)
    parts = []
    if kept:
        advice = []
        if free:
            advice.append(f"leave {free} out of --inputs if they do not act on {outputs}")
        if read:
            advice.append(f"{read} stay: the delay schedule reads them")
        parts.append(f"kept in the model with delay {dt.max_delay} (delay block "
                     f"{dt.max_delay - 1} on their own terms): " + "; ".join(advice))
    if dropped:
        parts.append(f"the term selection left {dropped} out of the model")
    return (f"enginebench: note: the delay tests found no significant effect of input(s) "
            f"{capped} at lags {dt.first_lag}..{dt.max_delay - 1}; " + "; ".join(parts))


def _schedule_options(args: argparse.Namespace, inputs: list[str]) -> dict[str, Any] | None:
    """``--delay-schedule`` and its options as :func:`identification.identify`'s
    ``delay_schedule`` mapping (``None`` without it); the options' own mistakes are errors."""
    if args.delay_schedule is None:
        given = [o for o, v in (("--schedule-inputs", args.schedule_inputs),
                                ("--schedule-max-delay", args.schedule_max_delay)) if v is not None]
        if given:
            raise ModelCommandError(f"{' and '.join(given)} "
                                    f"{'needs' if len(given) == 1 else 'need'} --delay-schedule "
                                    "FEATURES (the features of the scheduled delay)")
        return None
    features = [f.strip() for f in args.delay_schedule.split(",")]
    if any(not f for f in features):
        raise ModelCommandError(f"--delay-schedule: expected comma-separated expressions over "
                                f"the inputs; got {args.delay_schedule!r}")
    if len(set(features)) != len(features):
        raise ModelCommandError(f"--delay-schedule: repeated feature in {args.delay_schedule!r}")
    sched_inputs: Any = "all"
    if args.schedule_inputs is not None and args.schedule_inputs.strip() != "all":
        sched_inputs = split_names(args.schedule_inputs, "--schedule-inputs", ModelCommandError)
        unknown = [c for c in sched_inputs if c not in inputs]
        if unknown:
            raise ModelCommandError(f"--schedule-inputs: {unknown} are not among the --inputs "
                                    f"{inputs}")
    return {"inputs": sched_inputs, "features": features,
            "max_delay": (SCHEDULE_MAX_DELAY if args.schedule_max_delay is None
                          else args.schedule_max_delay)}


#: The options that say what the identification package's ``delay_schedule.FIELD`` errors mean.
_SCHEDULE_OPTIONS = {"delay_schedule.features": "--delay-schedule",
                     "delay_schedule.inputs": "--schedule-inputs",
                     "delay_schedule.max_delay": "--schedule-max-delay",
                     "delay_schedule": "--delay-schedule", "delay schedule": "--delay-schedule"}


def _schedule_error(message: str, held: list[str]) -> str | None:
    """The package's message about the schedule, worded with the option it came from (and the
    inputs left out as constant, which a feature may have read); ``None`` for other errors."""
    for prefix, option in _SCHEDULE_OPTIONS.items():
        if message.startswith(prefix):
            rest = message[len(prefix):].lstrip(":. ")
            named = [c for c in held if f"'{c}'" in message]
            note = (f" (input(s) {named} are constant over the data and left out)" if named
                    else "")
            return f"{option}: {rest}{note}"
    return None


def run(args: argparse.Namespace) -> int:
    """Run ``identify`` with parsed ``args``."""
    from identification import (IdentificationError, IdentificationWarning, fit_percent, identify,
                                make_basis)

    model_path = check_model_path(Path(args.model_path), ModelCommandError)
    outputs = split_names(args.outputs, "--output", ModelCommandError)
    inputs = split_names(args.inputs, "--inputs", ModelCommandError)
    if set(outputs) & set(inputs):
        raise ModelCommandError(f"channel(s) {sorted(set(outputs) & set(inputs))} given both as "
                                "output and input")
    schedule = _schedule_options(args, inputs)
    ds = read_data(args, args.data, ModelCommandError, channels=outputs + inputs)
    require_samples(ds, args.data, ModelCommandError)
    check_time_steps(ds, args.data, ModelCommandError)
    missing = [c for c in outputs + inputs if c not in ds.channels]
    if missing:
        raise ModelCommandError(f"{args.data}: no channel(s) {missing}; channels: "
                                f"{', '.join(ds.channels)} (--rename OLD:NEW renames a "
                                "recording's channels)")
    # a held input (a constant operating point) carries no information and makes the
    # identification's terms constant: leave it out and say so; a held output is an error
    held_out = ds.constant_channels(outputs)
    if held_out:
        raise ModelCommandError(f"{args.data}: output channel(s) {held_out} are constant over "
                                f"the data ({_held_values(ds, held_out)}); nothing to identify")
    held_in = ds.constant_channels(inputs)
    if len(held_in) == len(inputs):
        raise ModelCommandError(f"{args.data}: every input channel {held_in} is constant over the "
                                f"data ({_held_values(ds, held_in)}); nothing to identify from")
    if held_in:
        inputs = [c for c in inputs if c not in held_in]
        print(f"enginebench: warning: input channel(s) {held_in} are constant over the data "
              f"({_held_values(ds, held_in)}) and are left out of the model", file=sys.stderr)
    data = {c: ds.column(c) for c in outputs + inputs}
    extra: dict[str, Any] = {}
    if args.selection_budget is not None:
        extra["selection_budget"] = args.selection_budget
    if schedule is not None:
        extra["delay_schedule"] = schedule
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentificationWarning)
            basis: Any = args.basis
            if args.terms:
                basis = make_basis(args.basis, inputs,
                                   extra_terms=[t.strip() for t in args.terms.split(",")])
            res = identify(data, output_names=outputs, input_names=inputs, basis=basis,
                           criterion=args.criterion, delays=args.delays,
                           max_order=args.max_order, past_lag=args.past_lag, alpha=args.alpha,
                           sample_time=sample_time_of(ds), refine=args.refine,
                           focus=args.focus, **extra)
        # one-step-ahead fit on the identification data, as `enginebench predict` scores it
        y = np.column_stack([data[c] for c in outputs])
        u = np.column_stack([ds.column(c) for c in res.model.input_channels])
        fit = fit_percent(y, res.model.predict(y, u, horizon=1))
        res.model.save(model_path)
    except IdentificationError as exc:
        said = _schedule_error(str(exc), held_in) if schedule is not None else None
        raise ModelCommandError(f"{args.data}: {said or exc}") from None
    # the package's warnings (collinear terms) as one line each, like the CLI's errors
    for w in caught:
        if issubclass(w.category, IdentificationWarning):
            print(f"enginebench: warning: {' '.join(str(w.message).split())}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    note = _capped_note(res)
    if note is not None:
        print(note, file=sys.stderr)
    fits = {c: float(f) if np.isfinite(f) else None for c, f in zip(outputs, fit)}
    if args.json:
        out = res.to_json_dict()
        out["fit_percent"] = fits
        out["constant_inputs"] = held_in
        out["model_file"] = str(model_path)
        print(json.dumps(out, indent=1, allow_nan=False))
    else:
        print(res.summary())
        print("\none-step-ahead fit on the identification data: "
              + ", ".join(f"{c} {f:.2f} %" if f is not None else f"{c} undefined"
                          for c, f in fits.items()))
        print(f"\nwrote {model_path}")
    return 0
