"""``enginebench predict MODEL.json DATA [--horizon 1|K|inf] -o OUT``: predictions and fit.

Runs the model's K-step-ahead predictor (``inf``: pure simulation from the inputs) on a dataset,
writes ``time``, the measured outputs and ``<output>_pred`` (atomically, by the dataset writer) and
prints the fit per output as MATLAB's ``compare`` does (:func:`identification.fit_percent`):

    fit = 100 (1 - ||y - y_hat|| / ||y - mean(y)||)  [%]

over all samples (the predictor starts from a zero state, so the start-up transient counts).
A negative fit comes with a note giving the output's sample variance over the model's innovation
variance ``R_ii``: even the true model's one-step fit is only about ``100 (1 - 1/sqrt(ratio))``
percent, so an output that hardly varies beyond the noise (a constant operating point) fits
poorly with any model.  With ``--json`` the figures are printed as a JSON object: ``outputs``,
``horizon`` (``"inf"`` or an integer), ``fit_percent`` and ``variance_ratio`` per output (null
where undefined), ``n_samples``, ``notes`` and ``output_file``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from ._cmdutil import (add_data_check_options, add_recording_options, load_model, positive_int,
                       read_model_data, sample_time_of)
from .errors import ModelCommandError
from .dataset import Dataset, check_output_path

__all__ = ["NAME", "add_parser", "run", "parse_horizon", "poor_fit_note"]

NAME = "predict"


def parse_horizon(text: str) -> int | float:
    """``"1"``, ``"10"`` -> int; ``"inf"`` -> ``math.inf``."""
    if text.strip().lower() in ("inf", "infinity"):
        return math.inf
    return positive_int(text, "a positive integer or 'inf'")


def poor_fit_note(output: str, fit: float, ratio: float) -> str:
    """One line explaining the negative ``fit`` of ``output`` by its variance ``ratio``.

    ``ratio`` is the output's sample variance over the model's innovation variance: with
    one-step errors of variance ``R_ii`` the fit to expect is ``100 (1 - 1/sqrt(ratio))``.
    """
    expect = 100.0 * (1.0 - 1.0 / math.sqrt(ratio))
    head = (f"note: {output}: fit {fit:.2f} % is negative, i.e. the predictions are worse than "
            f"the output's mean; its sample variance is {ratio:.3g} times the model's innovation "
            f"variance, ")
    if expect < 50.0:
        return head + (f"so even the true model would fit only about {expect:.0f} % one step "
                       "ahead: the output hardly varies beyond the noise (e.g. a constant "
                       "operating point), and any model fits it poorly")
    return head + (f"so a model that describes these data should fit about {expect:.0f} % one "
                   "step ahead: the model does not (other operating range, or a changed plant?)")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``predict`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="predict a dataset's outputs with an identified model",
                              description="K-step-ahead prediction (or simulation with --horizon "
                              "inf) and the NRMSE fit per output.")
    p.add_argument("model", metavar="MODEL.json", help="model written by 'enginebench identify'")
    p.add_argument("data", metavar="DATA", help="dataset (.csv, .parquet, .mf4) or a recording "
                   "from elsewhere (text, Parquet, MDF4/MDF3)")
    p.add_argument("--horizon", type=parse_horizon, default=1, metavar="1|K|inf",
                   help="prediction horizon in samples, or inf to simulate (default 1)")
    p.add_argument("--initial-state", choices=["zero", "estimate"], default="zero",
                   help="with --horizon inf: simulate from a zero state (default) or from the "
                        "state that fits the record best (MATLAB compare's estimated initial "
                        "condition: a record that does not start at rest is then scored "
                        "without its start-up transient)")
    p.add_argument("-o", dest="out", metavar="OUT", required=True, help="dataset to write")
    add_data_check_options(p)
    add_recording_options(p)
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``predict`` with parsed ``args``."""
    from identification import IdentificationError, fit_percent

    if args.initial_state == "estimate" and args.horizon != math.inf:
        raise ModelCommandError(f"--initial-state estimate needs --horizon inf (the simulation); "
                                f"got --horizon {args.horizon}")
    out_path = check_output_path(Path(args.out))
    model = load_model(args.model, ModelCommandError)
    ds, y, u = read_model_data(model, args.data, ModelCommandError,
                               ignore_sample_time=args.ignore_sample_time, args=args)
    try:
        model.check_data(y, u)  # the measured outputs are written and scored for every horizon
        x0 = model.fit_initial_state(y, u) if args.initial_state == "estimate" else None
        y_hat = model.predict(y, u, horizon=args.horizon, x0=x0)
        fit_values = fit_percent(y, y_hat)  # raises on inf / NaN from an unstable model
    except IdentificationError as exc:
        raise ModelCommandError(f"{args.data}: {exc}") from None
    t = ds.column("time") if "time" in ds.channels else np.arange(ds.n_samples) * sample_time_of(ds)
    names = ["time"] + list(model.output_names) + [f"{o}_pred" for o in model.output_names]
    fits = {o: (float(f) if math.isfinite(f) else None)
            for o, f in zip(model.output_names, fit_values)}
    # sample variance over the innovation variance; undefined for a single sample
    ratios = {o: (float(np.var(y[:, i], ddof=1) / model.R[i, i]) if ds.n_samples > 1 else None)
              for i, o in enumerate(model.output_names)}
    notes = [poor_fit_note(o, fits[o], ratios[o]) for o in model.output_names
             if fits[o] is not None and fits[o] < 0]
    horizon = "inf" if args.horizon == math.inf else int(args.horizon)
    meta = {"command": "predict", "model": str(args.model), "data": str(args.data),
            "horizon": horizon, "initial_state": args.initial_state, "fit_percent": fits}
    Dataset(channels=tuple(names), data=np.column_stack([t, y, y_hat]), metadata=meta).write(out_path)
    if args.json:
        print(json.dumps({"outputs": list(model.output_names), "horizon": horizon,
                          "initial_state": args.initial_state, "fit_percent": fits,
                          "variance_ratio": ratios,
                          "n_samples": int(ds.n_samples), "notes": notes,
                          "output_file": str(out_path)}, indent=1, allow_nan=False))
        return 0
    label = "simulation" if horizon == "inf" else f"{horizon}-step prediction"
    if args.initial_state == "estimate":
        label += " from the fitted initial state"
    for o in model.output_names:
        fit = "undefined (constant output)" if fits[o] is None else f"{fits[o]:.2f} %"
        print(f"{o}: fit {fit} ({label}, {ds.n_samples} samples)")
    for note in notes:
        print(note)
    print(f"wrote {out_path}")
    return 0
