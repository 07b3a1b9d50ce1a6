"""Helpers shared by the model commands (``identify``, ``predict``, ``monitor``, ``theory``).

Argument types, channel lists, a dataset's sample time, and reading the channels a saved model
needs.  Every helper raises the calling command's own error class (a :class:`BenchError`), so the
CLI prints one line ``enginebench: error: ...`` and exits 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .dataset import TIME_NAMES, Dataset, check_writable, read_recording

if TYPE_CHECKING:
    from identification import InnovationsModel

__all__ = ["positive_int", "nonnegative_int", "positive_float", "probability", "split_names", "sample_time_of", "check_model_path",
           "load_model", "add_data_check_options", "require_samples", "check_time_steps",
           "read_model_data", "SAMPLE_TIME_RTOL", "add_recording_options", "read_data"]

#: Relative tolerance of the sample-time checks: the model's against the data's, and every time
#: step against the median step.
SAMPLE_TIME_RTOL = 1e-6


def _number(text: str, kind: type, ok, expected: str) -> int | float:
    """``kind(text)`` if it converts and ``ok(value)`` holds, else an argparse type error."""
    try:
        v = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}") from None
    if not ok(v):
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text.strip()}")
    return v


def positive_int(text: str, expected: str = "a positive integer") -> int:
    """argparse type: an integer >= 1 (``expected`` words the error message)."""
    return _number(text, int, lambda v: v >= 1, expected)


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _number(text, int, lambda v: v >= 0, "an integer >= 0")


def probability(text: str) -> float:
    """argparse type: a number in (0, 1)."""
    return _number(text, float, lambda v: 0 < v < 1, "a number in (0, 1)")


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    return _number(text, float, lambda v: math.isfinite(v) and v > 0, "a positive number")


def split_names(text: str, option: str, error: type[Exception]) -> list[str]:
    """``"afr,torque"`` -> ``["afr", "torque"]``; rejects empty and repeated names."""
    names = [s.strip() for s in text.split(",")]
    if not names or any(not s for s in names):
        raise error(f"{option}: expected comma-separated channel names; got {text!r}")
    if len(set(names)) != len(names):
        raise error(f"{option}: repeated channel name in {text!r}")
    return names


def sample_time_of(ds: Dataset) -> float:
    """The dataset's sample time: its metadata, else the step of its ``time`` channel, else 1."""
    meta = ds.metadata
    st = meta.get("sample_time") if hasattr(meta, "get") else None
    if isinstance(st, (int, float)) and st > 0:
        return float(st)
    if "time" in ds.channels and ds.n_samples > 1:
        dt = float(np.median(np.diff(ds.column("time"))))
        if dt > 0:
            return dt
    return 1.0


def check_model_path(path: Path, error: type[Exception]) -> Path:
    """Check, before any work, that a model file can be written to ``path`` (``.json``)."""
    if path.suffix.lower() != ".json":
        raise error(f"{path}: the model file must end in .json")
    return check_writable(path, error)


def load_model(path: str, error: type[Exception]) -> InnovationsModel:
    """:meth:`InnovationsModel.load`, its errors raised as ``error``."""
    from identification import IdentificationError, InnovationsModel

    try:
        return InnovationsModel.load(path)
    except IdentificationError as exc:
        raise error(str(exc)) from None


def add_data_check_options(parser: argparse.ArgumentParser) -> None:
    """Add the options of :func:`read_model_data`'s checks (``--ignore-sample-time``)."""
    parser.add_argument("--ignore-sample-time", action="store_true",
                        help="use the model on data at another sample time than it was "
                        "identified at (a warning instead of an error)")


def require_samples(ds: Dataset, path: str | Path, error: type[Exception], *,
                    minimum: int = 1) -> None:
    """Raise ``error`` naming ``path`` unless ``ds`` has channels and ``minimum`` samples."""
    if not ds.channels:
        raise error(f"{path}: no channels (an empty dataset)")
    if ds.n_samples < minimum:
        raise error(f"{path}: expected at least {minimum} sample(s); got {ds.n_samples}"
                    f"{' (no data rows)' if ds.n_samples == 0 else ''}")


def check_time_steps(ds: Dataset, path: str | Path, error: type[Exception]) -> float | None:
    """The median step of the ``time`` channel, checked to be uniform; None without one.

    Raises ``error`` naming ``path`` and the first row whose step from the previous row
    differs from the median step by more than :data:`SAMPLE_TIME_RTOL` (relative), or when
    the median step is not positive.
    """
    if "time" not in ds.channels or ds.n_samples < 2:
        return None
    t = ds.column("time")
    if not np.all(np.isfinite(t)):
        raise error(f"{path}: column 'time' contains NaN or inf at row "
                    f"{int(np.flatnonzero(~np.isfinite(t))[0])} (rows from 0)")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0:
        raise error(f"{path}: column 'time' must increase; got a median step of {dt:g}")
    # rows dropped by --drop-nan leave gaps of whole steps
    k = np.maximum(np.rint(steps / dt), 1) if ds.metadata.get("dropped_rows") else 1.0
    bad = np.flatnonzero(~(np.abs(steps - k * dt) <= SAMPLE_TIME_RTOL * dt * k))
    if bad.size:
        r = int(bad[0]) + 1
        raise error(f"{path}: non-uniform time steps: expected every step to be the median "
                    f"{dt:.7g} s; got {steps[r - 1]:.7g} s from row {r - 1} to row {r} (time "
                    f"{t[r - 1]:.7g} to {t[r]:.7g} s; {bad.size} such step(s), rows from 0); "
                    "resample to a uniform grid")
    return dt


def _recorded_sample_time(ds: Dataset, path: str | Path, error: type[Exception]
                          ) -> float | None:
    """The dataset's sample time as :func:`sample_time_of` finds it, None when not recorded."""
    dt = check_time_steps(ds, path, error)
    meta = ds.metadata
    st = meta.get("sample_time") if hasattr(meta, "get") else None
    if isinstance(st, (int, float)) and st > 0:
        return float(st)
    return dt


def add_recording_options(parser: argparse.ArgumentParser) -> None:
    """Add the options of :func:`bench.dataset.read_recording` (plain CSV / Parquet / MDF)."""
    g = parser.add_argument_group(
        "recordings from elsewhere", "a plain .csv/.txt/.dat/.tsv with a header row (or "
        "--columns), a .parquet without enginebench metadata, or an ASAM MDF .mf4/.mdf (MDF4 "
        "or MDF3, needs asammdf: the channels the command needs, resampled to one grid); "
        "enginebench's own files are read as they are")
    g.add_argument("--time-column", metavar="NAME", default=None,
                   help=f"time column [s] (default: the first of {', '.join(TIME_NAMES)})")
    g.add_argument("--sample-time", type=positive_float, metavar="SECONDS", default=None,
                   help="sample time of a recording without a time column; of an MDF "
                   "recording, the step of the grid its channels are resampled to (default: "
                   "the slowest channel's)")
    g.add_argument("--resample", choices=("hold", "linear"), default=None,
                   help="how an MDF recording's channels are brought to the grid: hold (the "
                   "latest sample at or before each grid time, default) or linear")
    g.add_argument("--delimiter", metavar="D", default=None,
                   help="',', ';', 'tab', 'whitespace' or one character (default: sniffed)")
    g.add_argument("--decimal", choices=(".", ","), default=None,
                   help="decimal point (default: ',' when the delimiter is not a comma and the "
                   "first data line holds one)")
    g.add_argument("--columns", metavar="NAME,NAME,...", default=None,
                   help="channel names of a file without a header row")
    g.add_argument("--rename", action="append", default=[], metavar="OLD:NEW",
                   help="rename a channel of the recording (repeatable), e.g. Lambda1:afr; in "
                   "an MDF file OLD may be NAME@GROUP (groups from 0) to pick one of a name "
                   "found in several groups; pass the same renaming to predict and monitor as "
                   "to identify")
    nan = g.add_mutually_exclusive_group()
    nan.add_argument("--drop-nan", action="store_true",
                     help="drop rows with NaN or empty cells instead of stopping at the first")
    nan.add_argument("--interpolate-gaps", action="store_true",
                     help="go on over NaN or empty cells and missing samples: interior runs "
                     "and missing time stamps (steps of whole sample times) are interpolated "
                     "linearly, rows before every channel has a value or after one has its "
                     "last are dropped (no extrapolation)")


def read_data(args: argparse.Namespace, path: str, error: type[Exception], *,
              channels: list[str] | None = None) -> Dataset:
    """:func:`read_recording` of ``path`` with the options of :func:`add_recording_options`.

    ``channels``: the ones the command needs (an MDF recording reads only these).
    """
    columns = None if getattr(args, "columns", None) is None else \
        split_names(args.columns, "--columns", error)
    return read_recording(path, time_column=getattr(args, "time_column", None),
                          sample_time=getattr(args, "sample_time", None),
                          delimiter=getattr(args, "delimiter", None),
                          decimal=getattr(args, "decimal", None), columns=columns,
                          rename=getattr(args, "rename", None) or (),
                          drop_nan=getattr(args, "drop_nan", False),
                          interpolate_gaps=getattr(args, "interpolate_gaps", False),
                          channels=channels, resample=getattr(args, "resample", None))


def read_model_data(model: InnovationsModel, data_path: str, error: type[Exception], *,
                    ignore_sample_time: bool = False, args: argparse.Namespace | None = None
                    ) -> tuple[Dataset, np.ndarray, np.ndarray]:
    """The channels a model reads, from a dataset file, checked against the model.

    Checks that the file has samples and the model's channels, that its ``time`` steps are
    uniform, and that its sample time (metadata ``sample_time``, else the ``time`` step) is the
    model's within :data:`SAMPLE_TIME_RTOL`; data without a recorded sample time pass.

    Parameters
    ----------
    model : InnovationsModel
    data_path : str
        The dataset file.
    error : type of Exception
        The command's error class, raised with a one-line message naming ``data_path``.
    ignore_sample_time : bool
        A sample-time mismatch prints a one-line warning on stderr instead of raising
        (``--ignore-sample-time``, :func:`add_data_check_options`).
    args : argparse.Namespace, optional
        The options of :func:`add_recording_options` (a plain recording, ``--rename``).

    Returns
    -------
    ds : Dataset
    y : (n_samples, p) ndarray
        The model's outputs.
    u : (n_samples, n_channels) ndarray
        The model's raw input channels.
    """
    need = list(model.input_channels) + list(model.output_names)
    ds = read_data(args or argparse.Namespace(), data_path, error, channels=need)
    require_samples(ds, data_path, error)
    missing = [c for c in need if c not in ds.channels]
    if missing:
        raise error(f"{data_path}: no channel(s) {missing} that the model needs; "
                    f"channels: {', '.join(ds.channels)} (--rename OLD:NEW maps a recording's "
                    "names to the model's)")
    dt = _recorded_sample_time(ds, data_path, error)
    if dt is not None and abs(dt - model.sample_time) > SAMPLE_TIME_RTOL * model.sample_time:
        message = (f"{data_path}: sample time {dt:.7g} s, but the model was identified at "
                   f"{model.sample_time:.7g} s")
        if not ignore_sample_time:
            how = (f"--sample-time {model.sample_time:.7g} resamples an MDF recording to it"
                   if ds.metadata.get("format") == "mdf" else "resample the data")
            raise error(f"{message}; {how}, or pass --ignore-sample-time to use the model "
                        "anyway")
        print(f"enginebench: warning: {message}; used anyway (--ignore-sample-time), one "
              "model step per data sample", file=sys.stderr)
    u = np.column_stack([ds.column(c) for c in model.input_channels])
    y = np.column_stack([ds.column(c) for c in model.output_names])
    return ds, y, u
