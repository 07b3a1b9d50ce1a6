"""Helpers shared by the model commands (``identify``, ``predict``, ``monitor``, ``theory``).

Argument types, channel lists, a dataset's sample time, and reading the channels a saved model
needs.  Every helper raises the calling command's own error class (a :class:`BenchError`), so the
CLI prints one line ``enginebench: error: ...`` and exits 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .dataset import Dataset, check_writable, read_dataset

if TYPE_CHECKING:
    from identification import InnovationsModel

__all__ = ["positive_int", "probability", "split_names", "sample_time_of", "check_model_path",
           "load_model", "read_model_data"]


def positive_int(text: str, expected: str = "a positive integer") -> int:
    """argparse type: an integer >= 1 (``expected`` words the error message)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {v}")
    return v


def probability(text: str) -> float:
    """argparse type: a number in (0, 1)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1); got {text!r}") from None
    if not 0 < v < 1:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1); got {v}")
    return v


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


def read_model_data(model: InnovationsModel, data_path: str, error: type[Exception]
                    ) -> tuple[Dataset, np.ndarray, np.ndarray]:
    """The channels a model reads, from a dataset file.

    Returns
    -------
    ds : Dataset
    y : (n_samples, p) ndarray
        The model's outputs.
    u : (n_samples, n_channels) ndarray
        The model's raw input channels.
    """
    ds = read_dataset(data_path)
    need = list(model.input_channels) + list(model.output_names)
    missing = [c for c in need if c not in ds.channels]
    if missing:
        raise error(f"{data_path}: no channel(s) {missing} that the model needs; "
                    f"channels: {', '.join(ds.channels)}")
    u = np.column_stack([ds.column(c) for c in model.input_channels])
    y = np.column_stack([ds.column(c) for c in model.output_names])
    return ds, y, u
