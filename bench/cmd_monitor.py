"""``enginebench monitor MODEL.json DATA --fault NAME:KIND:CHANNEL ... -o SCORES``: fault monitoring.

Scores a dataset with an identified model and the given fault parameterisations (Larimore
§IV-X): writes the score statistics as a dataset (``.csv`` or ``.parquet``, atomically) with the
columns ``time``, ``W_U`` (joint), ``W_U[NAME]`` (marginal, per fault), ``W_proj[NAME]``
(nuisance-projected), ``W_window`` / ``W_glr`` / ``glr_onset`` / ``W_robust`` when asked for,
``score[NAME]`` (per-sample score), ``z[NAME]`` (standardised per-sample score) and ``flagged``
(1 for a flagged outlier); prints the summary, or with ``--json`` a JSON object with at least
``information_per_sample`` (fault order as given), ``df``, ``threshold``, ``chi2_threshold``,
``alarm_time``, ``flagged_samples``, the fault onset and per statistic the detection delay (in
samples and seconds), the false alarms before the onset and every alarm episode.

Thresholds: the chi-square level at ``--alpha`` by default; ``--threshold H``; or
``--calibrate NOFAULT_DATA [--factor K]``, the paper's rule (§VI-VII): K (default 2) times the
maximum of each statistic on fault-free data, scored with the same model and options.  The
fault onset comes from the dataset's metadata (its scenario, or the ground-truth columns) or
``--onset``; alarms before it are false alarms.  On samples known to be fault-free an exact
block chi-square test checks that the statistic is calibrated, and a one-line warning says so
when it is not (a mismodelled baseline: use ``--calibrate``).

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
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._cmdutil import (
    add_data_check_options,
    add_recording_options,
    nonnegative_int,
    positive_float,
    positive_int,
    probability,
    read_model_data,
    sample_time_of,
)
from .dataset import Dataset, check_output_path
from .errors import MonitorCommandError
from .faults import RecordedFaults, recorded_faults

__all__ = ["NAME", "add_parser", "run", "MonitorCommandError"]

NAME = "monitor"
#: A block calibration test p-value below this on fault-free samples prints the warning.
CALIBRATION_LEVEL = 1e-3
#: Alarm episodes listed per statistic in the text summary (the JSON has all).
EPISODES_SHOWN = 5


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``monitor`` on the CLI's subparsers."""
    p = subparsers.add_parser(NAME, help="score-statistic fault monitoring of a dataset",
                              description="Score test statistics W_U = U' I^-1 U (Larimore eq. 11) "
                              "of fault parameters on a dataset, with isolation, unknown-onset "
                              "and outlier-robust variants.")
    p.add_argument("model", metavar="MODEL.json", help="model written by 'enginebench identify'")
    p.add_argument("data", metavar="DATA", help="dataset (.csv, .parquet, .mf4) or a recording "
                   "from elsewhere (text, Parquet, MDF4/MDF3)")
    p.add_argument("--fault", action="append", required=True, metavar="NAME:KIND:CHANNEL",
                   help="fault parameter (repeatable); KIND is output_bias, input_bias or "
                   "input_gain")
    p.add_argument("--alpha", type=probability, default=0.01,
                   help="level of the chi-square thresholds (default 0.01)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--threshold", type=positive_float, metavar="H",
                   help="alarm threshold of every statistic instead of the chi-square level")
    g.add_argument("--calibrate", metavar="NOFAULT_DATA",
                   help="thresholds at --factor times each statistic's maximum on this "
                   "fault-free dataset (the paper's rule, §VI)")
    p.add_argument("--factor", type=positive_float, default=None, metavar="K",
                   help="factor of --calibrate (default 2, the paper's 'twice the maximum', "
                   "monitoring.PAPER_FACTOR)")
    p.add_argument("--onset", type=onset_value, default=None, metavar="SECONDS|none",
                   help="fault onset [s] ('none': the data are fault-free); default: from the "
                   "dataset's metadata")
    p.add_argument("--window", type=positive_int, metavar="N",
                   help="also the sliding-window statistic over the last N samples")
    p.add_argument("--glr-window", type=positive_int, metavar="L",
                   help="also the window-limited GLR over the onset (segments of m..L samples)")
    p.add_argument("--glr-min-window", type=positive_int, default=1, metavar="M",
                   help="shortest GLR segment (default 1)")
    p.add_argument("--robust", action="store_true",
                   help="also the Huber-robust statistic (flagged outliers down-weighted)")
    p.add_argument("--start", choices=("steady", "kalman"), default="steady",
                   help="start-up: 'steady' (steady-state predictor from a zero state, the "
                   "first --burn-in samples discarded; default) or 'kalman' (time-varying "
                   "Kalman filter from the states' covariance over the data, nothing discarded)")
    p.add_argument("--burn-in", type=nonnegative_int, default=None, metavar="B",
                   help="start-up samples discarded (default: until the predictor has forgotten "
                   "its zero start, monitoring.startup_samples, never fewer than the paper's 29; "
                   "0 with --start kalman)")
    p.add_argument("--information", choices=("expected", "observed"), default="expected",
                   help="information in W_U (default expected)")
    p.add_argument("--outlier-threshold", type=positive_float, default=5.0, metavar="T",
                   help="flag samples beyond T robust (median/MAD) sigmas (default 5)")
    add_data_check_options(p)
    add_recording_options(p)
    p.add_argument("-o", dest="out", metavar="SCORES", required=True,
                   help="scores dataset to write (.csv or .parquet)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of text")
    p.set_defaults(run=run)
    return p


def onset_value(text: str) -> float | str:
    """argparse type of ``--onset``: a time >= 0 [s] or ``none``."""
    if text.strip().lower() == "none":
        return "none"
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a time in seconds or 'none'; got {text!r}"
                                         ) from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected a time >= 0 s or 'none'; got {text!r}")
    return v


@dataclass(frozen=True, slots=True)
class _Options:
    """The monitor options shared by the NoFault calibration run and the run on DATA."""

    faults: tuple
    alpha: float
    information: str
    window: int | None
    glr_window: int | None
    glr_min_window: int
    robust: bool
    outlier_threshold: float
    start: str
    burn_in: int | None


def _score(model, options: _Options, ds: Dataset, y: np.ndarray, u: np.ndarray, path: str,
           thresholds: dict[str, float] | None = None):
    """:func:`monitoring.monitor` of one dataset; errors name ``path``."""
    from identification import IdentificationError
    from monitoring import MonitoringError, monitor, state_spread

    # Without a time channel or a recorded sample time, the model's sample time (monitor's default).
    t = ds.column("time") if "time" in ds.channels else \
        np.arange(ds.n_samples) * sample_time_of(ds) if "sample_time" in ds.metadata else None
    p0 = None
    if options.start == "kalman":
        p0 = state_spread(model, y, u)
    try:
        return monitor(model, options.faults, y, u, time=t, burn_in=options.burn_in,
                       initial_covariance=p0, information=options.information,
                       alpha=options.alpha, window=options.window,
                       glr_window=options.glr_window, glr_min_window=options.glr_min_window,
                       robust=options.robust, outlier_threshold=options.outlier_threshold,
                       thresholds=thresholds)
    except (MonitoringError, IdentificationError) as exc:
        raise MonitorCommandError(f"{path}: {exc}") from None


def _recorded(ds: Dataset) -> RecordedFaults:
    """The dataset's own fault record; its scenario is read with the whole scenario schema, so
    the data of a virtual test (``enginebench run``: test sections in its text) are read too."""
    from .suite.spec import SUITE_SCHEMA

    return recorded_faults(ds.metadata, ds.channels, ds.column, schema=SUITE_SCHEMA)


def _faults_of(ds: Dataset, onset_option: float | str | None) -> RecordedFaults:
    """The data's fault schedule: ``--onset`` if given, else the dataset's own record."""
    if onset_option == "none":
        return RecordedFaults(known=True, onset=None, description="no fault (--onset none)")
    if onset_option is not None:
        return RecordedFaults(known=True, onset=float(onset_option),
                              description=f"a fault from {onset_option:g} s (--onset)")
    return _recorded(ds)


def _calibration(model, options: _Options, args: argparse.Namespace):
    """The thresholds of ``--calibrate NOFAULT_DATA`` (None without it)."""
    from monitoring import PAPER_FACTOR, MonitoringError, calibrate

    if args.calibrate is None:
        if args.factor is not None:
            raise MonitorCommandError("--factor needs --calibrate NOFAULT_DATA")
        return None
    ds, y, u = read_model_data(model, args.calibrate, MonitorCommandError,
                               ignore_sample_time=args.ignore_sample_time, args=args)
    schedule = _recorded(ds)
    if schedule.known and not schedule.fault_free:
        raise MonitorCommandError(f"--calibrate {args.calibrate}: expected fault-free data; its "
                                  f"record says {schedule.description}")
    res = _score(model, options, ds, y, u, args.calibrate)
    try:
        return calibrate(res, PAPER_FACTOR if args.factor is None else args.factor,
                         source=str(args.calibrate))
    except MonitoringError as exc:
        raise MonitorCommandError(f"--calibrate {args.calibrate}: {exc}") from None


def run(args: argparse.Namespace) -> int:
    """Run ``monitor`` with parsed ``args``."""
    from identification import IdentificationError, InnovationsModel
    from monitoring import MonitoringError, parse_fault

    out_path = check_output_path(Path(args.out))
    try:
        faults = tuple(parse_fault(s) for s in args.fault)
        model = InnovationsModel.load(args.model)
    except (MonitoringError, IdentificationError) as exc:
        raise MonitorCommandError(str(exc)) from None
    if model.info.get("focus") == "simulation":
        # the score statistic runs on the one-step predictor; this model's G was fitted for
        # simulation (K kept from CVA, R re-estimated), so say which model the monitor has
        print(f"enginebench: note: {args.model} was identified with --focus simulation (G fitted "
              "to the simulation error); the monitor scores its one-step predictor, which a "
              "--focus prediction model fits best", file=sys.stderr)
    options = _Options(faults=faults, alpha=args.alpha, information=args.information,
                       window=args.window, glr_window=args.glr_window,
                       glr_min_window=args.glr_min_window, robust=args.robust,
                       outlier_threshold=args.outlier_threshold, start=args.start,
                       burn_in=args.burn_in)
    calibration = _calibration(model, options, args)
    ds, y, u = read_model_data(model, args.data, MonitorCommandError,
                               ignore_sample_time=args.ignore_sample_time, args=args)
    if calibration is not None:
        thresholds = dict(calibration.thresholds)
    elif args.threshold is not None:
        thresholds = {name: args.threshold for name in _computed(options)}
    else:
        thresholds = None
    res = _score(model, options, ds, y, u, args.data, thresholds)
    schedule = _faults_of(ds, args.onset)
    try:
        assessments = res.assess(schedule.onset)
    except MonitoringError as exc:
        raise MonitorCommandError(f"{args.data}: {exc}") from None
    check = res.calibration_test(schedule.onset) if schedule.known else None
    cols = res.columns()
    meta = {"command": "monitor", "model": str(args.model), "data": str(args.data),
            "faults": list(args.fault), "alpha": args.alpha, "burn_in": res.burn_in,
            "start": args.start, "information": args.information, "threshold": res.threshold,
            "chi2_threshold": res.chi2_threshold, "thresholds": res.thresholds_in_use(),
            "df": res.df, "onset": schedule.onset,
            "calibration": None if calibration is None else calibration.to_json_dict()}
    Dataset(channels=tuple(cols), data=np.column_stack(list(cols.values())),
            metadata=meta).write(out_path)
    if check is not None and res.threshold_source == "chi2" and check.pvalue < CALIBRATION_LEVEL:
        where = "fault-free data" if schedule.onset is None else \
            f"the samples before the fault onset at {schedule.onset:g} s"
        print(f"enginebench: warning: {args.data}: the statistic is out of calibration on "
              f"{where}: {100 * check.share_over_level:.3g} % of samples over the chi-square "
              f"level (alpha {res.alpha:g}), block test {check.statistic:.4g} on "
              f"chi2({check.df}), p = {check.pvalue:.3g}; the model does not fit these data as "
              "its noise says, so chi-square alarms are not detections: set the threshold from "
              "fault-free data with --calibrate NOFAULT_DATA", file=sys.stderr)
    if args.json:
        summary = res.to_json_dict()
        summary.update(
            thresholds_chi2={name: level for name, _, level in res.statistic_paths()},
            calibration=None if calibration is None else calibration.to_json_dict(),
            start=args.start,
            faults_in_data={"known": schedule.known, "onset_time": schedule.onset,
                            "description": schedule.description},
            onset_time=schedule.onset,
            onset_index=assessments[0].onset_index,
            detection={a.statistic: a.to_json_dict() for a in assessments},
            detection_delay_samples=assessments[0].delay_samples,
            detection_delay_seconds=assessments[0].delay_seconds,
            false_alarms=len(assessments[0].false_alarms),
            episodes={name: [e.to_json_dict() for e in res.episodes(name)]
                      for name, _, _ in res.statistic_paths()},
            calibration_test=None if check is None else check.to_json_dict(),
            scores=str(out_path))
        print(json.dumps(summary, indent=1, allow_nan=False))
    else:
        print(res.summary())
        if calibration is not None:
            print("  " + calibration.summary())
        print(f"  faults in the data: {schedule.description}")
        for a in assessments:
            print("  " + a.summary())
        for name, _, _ in res.statistic_paths():
            eps = res.episodes(name)
            if eps:
                more = f" (first {EPISODES_SHOWN})" if len(eps) > EPISODES_SHOWN else ""
                print(f"  {name}: {len(eps)} alarm episode(s){more}: "
                      + "; ".join(e.summary() for e in eps[:EPISODES_SHOWN]))
        if check is not None:
            print(f"  calibration on fault-free samples: block test {check.statistic:.4g} on "
                  f"chi2({check.df}), p = {check.pvalue:.3g}")
        print(f"wrote {out_path}")
    return 0


def _computed(options: _Options) -> tuple[str, ...]:
    """The statistics a run with ``options`` computes."""
    return tuple(name for name, on in (("cumulative", True), ("window", options.window is not None),
                                       ("glr", options.glr_window is not None),
                                       ("robust", options.robust)) if on)
