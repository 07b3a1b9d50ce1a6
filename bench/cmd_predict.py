"""``enginebench predict MODEL.json DATA [--horizon 1|K|inf] -o OUT``: predictions and fit.

Runs the model's K-step-ahead predictor (``inf``: pure simulation from the inputs) on a dataset,
writes ``time``, the measured outputs and ``<output>_pred`` (atomically, by the dataset writer) and
prints the fit per output as MATLAB's ``compare`` does:

    fit = 100 (1 - ||y - y_hat|| / ||y - mean(y)||)  [%]

over all samples (the predictor starts from a zero state, so the start-up transient counts).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ._cmdutil import load_model, positive_int, read_model_data, sample_time_of
from .cmd_identify import ModelCommandError
from .dataset import Dataset, check_output_path

__all__ = ["NAME", "add_parser", "run", "parse_horizon", "fit_percent"]

NAME = "predict"


def parse_horizon(text: str) -> int | float:
    """``"1"``, ``"10"`` -> int; ``"inf"`` -> ``math.inf``."""
    if text.strip().lower() in ("inf", "infinity"):
        return math.inf
    return positive_int(text, "a positive integer or 'inf'")


def fit_percent(y: np.ndarray, y_hat: np.ndarray) -> np.ndarray:
    """NRMSE fit per column, ``100 (1 - ||y - y_hat|| / ||y - mean y||)``.

    Parameters
    ----------
    y, y_hat : (n_samples, p) ndarray

    Returns
    -------
    (p,) ndarray
    """
    den = np.linalg.norm(y - y.mean(axis=0), axis=0)
    num = np.linalg.norm(y - y_hat, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, 100.0 * (1.0 - num / den), np.nan)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``predict`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="predict a dataset's outputs with an identified model",
                              description="K-step-ahead prediction (or simulation with --horizon "
                              "inf) and the NRMSE fit per output.")
    p.add_argument("model", metavar="MODEL.json", help="model written by 'enginebench identify'")
    p.add_argument("data", metavar="DATA", help="dataset (.csv or .parquet)")
    p.add_argument("--horizon", type=parse_horizon, default=1, metavar="1|K|inf",
                   help="prediction horizon in samples, or inf to simulate (default 1)")
    p.add_argument("-o", dest="out", metavar="OUT", required=True, help="dataset to write")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``predict`` with parsed ``args``."""
    from identification import IdentificationError

    out_path = check_output_path(Path(args.out))
    model = load_model(args.model, ModelCommandError)
    ds, y, u = read_model_data(model, args.data, ModelCommandError)
    try:
        model.check_data(y, u)  # the measured outputs are written and scored for every horizon
        y_hat = model.predict(y, u, horizon=args.horizon)
    except IdentificationError as exc:
        raise ModelCommandError(f"{args.data}: {exc}") from None
    t = ds.column("time") if "time" in ds.channels else np.arange(ds.n_samples) * sample_time_of(ds)
    names = ["time"] + list(model.output_names) + [f"{o}_pred" for o in model.output_names]
    fits = fit_percent(y, y_hat)
    horizon = "inf" if args.horizon == math.inf else int(args.horizon)
    meta = {"command": "predict", "model": str(args.model), "data": str(args.data),
            "horizon": horizon,
            "fit_percent": {o: (None if not np.isfinite(f) else float(f))
                            for o, f in zip(model.output_names, fits)}}
    Dataset(channels=tuple(names), data=np.column_stack([t, y, y_hat]), metadata=meta).write(out_path)
    label = "simulation" if horizon == "inf" else f"{horizon}-step prediction"
    for o, f in zip(model.output_names, fits):
        print(f"{o}: fit {f:.2f} % ({label}, {ds.n_samples} samples)")
    print(f"wrote {out_path}")
    return 0
