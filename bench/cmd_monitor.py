"""``enginebench monitor MODEL.json DATA --fault NAME:KIND:CHANNEL ... -o SCORES``: fault monitoring.

Scores a dataset with an identified model and the given fault parameterisations (Larimore
§IV-X): writes the score statistics as a dataset (``.csv`` or ``.parquet``, atomically) with the
columns ``time``, ``W_U`` (joint), ``W_U[NAME]`` (marginal, per fault), ``W_proj[NAME]``
(nuisance-projected), ``W_window`` / ``W_glr`` / ``glr_onset`` / ``W_robust`` when asked for,
``score[NAME]`` (per-sample score), ``z[NAME]`` (standardised per-sample score) and ``flagged``
(1 for a flagged outlier); prints the summary, or with ``--json`` a JSON object with at least
``information_per_sample`` (fault order as given), ``df``, ``threshold``, ``alarm_time`` and
``flagged_samples``.

Fault kinds: ``output_bias`` (recorded output = nominal + b), ``input_bias`` (recorded input =
nominal + c), ``input_gain`` (the engine sees gamma times the recorded input; data with
``fpw / 0.7`` are a clog gamma = 0.7).  Example::

    enginebench monitor model.json fault.csv --fault bias:output_bias:afr \\
        --fault clog:input_gain:fpw --window 500 --robust -o scores.csv --json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from ._cmdutil import positive_int, probability, read_model_data, sample_time_of
from .dataset import Dataset, check_output_path
from .errors import BenchError

__all__ = ["NAME", "add_parser", "run", "MonitorCommandError"]

NAME = "monitor"


class MonitorCommandError(BenchError, ValueError):
    """A user mistake in ``monitor`` / ``theory`` (bad fault spec, data the model cannot use)."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``monitor`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="score-statistic fault monitoring of a dataset",
                              description="Score test statistics W_U = U' I^-1 U (Larimore eq. 11) "
                              "of fault parameters on a dataset, with isolation, unknown-onset "
                              "and outlier-robust variants.")
    p.add_argument("model", metavar="MODEL.json", help="model written by 'enginebench identify'")
    p.add_argument("data", metavar="DATA", help="dataset (.csv or .parquet)")
    p.add_argument("--fault", action="append", required=True, metavar="NAME:KIND:CHANNEL",
                   help="fault parameter (repeatable); KIND is output_bias, input_bias or "
                   "input_gain")
    p.add_argument("--alpha", type=probability, default=0.01,
                   help="level of the thresholds (default 0.01)")
    p.add_argument("--window", type=positive_int, metavar="N",
                   help="also the sliding-window statistic over the last N samples")
    p.add_argument("--glr-window", type=positive_int, metavar="L",
                   help="also the window-limited GLR over the onset (segments of m..L samples)")
    p.add_argument("--glr-min-window", type=positive_int, default=1, metavar="M",
                   help="shortest GLR segment (default 1)")
    p.add_argument("--robust", action="store_true",
                   help="also the Huber-robust statistic (flagged outliers down-weighted)")
    p.add_argument("--burn-in", type=int, default=29, metavar="B",
                   help="start-up samples discarded (default 29, as the paper)")
    p.add_argument("--information", choices=("expected", "observed"), default="expected",
                   help="information in W_U (default expected)")
    p.add_argument("--outlier-threshold", type=float, default=5.0, metavar="T",
                   help="flag samples beyond T robust (median/MAD) sigmas (default 5)")
    p.add_argument("-o", dest="out", metavar="SCORES", required=True,
                   help="scores dataset to write (.csv or .parquet)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of text")
    p.set_defaults(run=run)
    return p


def _detection_json(det) -> dict | None:
    if det is None:
        return None
    out = {"threshold": det.threshold, "index": det.index, "time": det.time}
    if det.onset_index is not None:
        out.update(onset_index=det.onset_index, onset_time=det.onset_time)
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def run(args: argparse.Namespace) -> int:
    """Run ``monitor`` with parsed ``args``."""
    from identification import IdentificationError, InnovationsModel
    from monitoring import MonitoringError, monitor, parse_fault

    out_path = check_output_path(Path(args.out))
    try:
        faults = [parse_fault(s) for s in args.fault]
        model = InnovationsModel.load(args.model)
    except (MonitoringError, IdentificationError) as exc:
        raise MonitorCommandError(str(exc)) from None
    ds, y, u = read_model_data(model, args.data, MonitorCommandError)
    # Without a time channel or a recorded sample time, the model's sample time (monitor's default).
    t = ds.column("time") if "time" in ds.channels else \
        np.arange(ds.n_samples) * sample_time_of(ds) if "sample_time" in ds.metadata else None
    try:
        res = monitor(model, faults, y, u, time=t, burn_in=args.burn_in,
                      information=args.information, alpha=args.alpha, window=args.window,
                      glr_window=args.glr_window, glr_min_window=args.glr_min_window,
                      robust=args.robust, outlier_threshold=args.outlier_threshold)
    except (MonitoringError, IdentificationError) as exc:
        raise MonitorCommandError(f"{args.data}: {exc}") from None
    cols = res.columns()
    meta = {"command": "monitor", "model": str(args.model), "data": str(args.data),
            "faults": list(args.fault), "alpha": args.alpha, "burn_in": res.burn_in,
            "information": args.information, "threshold": res.threshold, "df": res.df}
    Dataset(channels=tuple(cols), data=np.column_stack(list(cols.values())),
            metadata=meta).write(out_path)
    if args.json:
        summary = {
            "faults": list(res.fault_names),
            "df": res.df,
            "alpha": res.alpha,
            "threshold": res.threshold,
            "n_samples": int(ds.n_samples),
            "n_used": int(res.n_used[-1]),
            "statistic": res.statistic,
            "pvalue": res.pvalue,
            "statistic_marginal": dict(zip(res.fault_names, res.W_marginal[-1].tolist())),
            "statistic_projected": dict(zip(res.fault_names, res.W_projected[-1].tolist())),
            "theta_hat": dict(zip(res.fault_names, res.theta_hat.tolist())),
            "information_per_sample": res.information_per_sample.tolist(),
            "score_correlation": res.score_correlation.tolist(),
            "alarm_time": res.alarm.time,
            "alarm_index": res.alarm.index,
            "window_alarm": _detection_json(res.window_alarm),
            "glr_alarm": _detection_json(res.glr_alarm),
            "glr_threshold": res.glr_threshold,
            "robust_alarm": _detection_json(res.robust_alarm),
            "robust_statistic": None if res.W_robust is None else _finite(res.W_robust[-1]),
            "flagged_samples": res.outliers.flagged.tolist(),
            "scores": str(out_path),
        }
        print(json.dumps(summary, indent=1, allow_nan=False))
    else:
        print(res.summary())
        print(f"wrote {out_path}")
    return 0
