"""Input-output records as :func:`identification.identify` takes them, checked once.

Arrays are ``(n_samples, n_channels)``, time first, channels named; a mapping
of named channels may hold both outputs and inputs.  :func:`read_channels` is
the one place that checks shapes, lengths and finiteness, with messages that
name the argument and the channels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._errors import DataError, IdentificationError

__all__ = ["ChannelData", "read_channels"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelData:
    """Checked outputs and raw inputs; immutable.

    Attributes
    ----------
    y : (n_samples, p) ndarray
    u : (n_samples, n_channels) ndarray
    output_names, input_names : tuple of str
    """

    y: np.ndarray
    u: np.ndarray
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]


def read_channels(y: Any, u: Any, output_names: Sequence[str],
                  input_names: Sequence[str]) -> ChannelData:
    """Outputs and inputs from arrays ``y, u`` or from one mapping ``y`` of named channels.

    Parameters
    ----------
    y : (n_samples, p) array_like or mapping of str to (n_samples,) array_like
    u : (n_samples, n_channels) array_like or None
        Required with an array ``y``, omitted with a mapping.
    output_names, input_names : sequence of str

    Raises
    ------
    IdentificationError
        Both or neither of a mapping and ``u``.
    DataError
        Missing channels, wrong shapes (naming the expected shape), different
        lengths, NaN or inf (naming the channels).
    """
    if isinstance(y, Mapping):
        if u is not None:
            raise IdentificationError("give either a mapping of channels or arrays y and u, not both")
        yv = _channels_from(y, output_names, "outputs")
        uv = _channels_from(y, input_names, "inputs")
    else:
        if u is None:
            raise IdentificationError("u is required when y is an array")
        yv = _channels_from(y, output_names, "y")
        uv = _channels_from(u, input_names, "u")
    if yv.shape[0] != uv.shape[0]:
        raise DataError(f"y has {yv.shape[0]} samples but u has {uv.shape[0]}")
    _check_finite(yv, output_names, "outputs")
    _check_finite(uv, input_names, "inputs")
    return ChannelData(y=yv, u=uv, output_names=tuple(output_names),
                       input_names=tuple(input_names))


def _channels_from(data: Any, names: Sequence[str], what: str) -> np.ndarray:
    if isinstance(data, Mapping):
        missing = [n for n in names if n not in data]
        if missing:
            raise DataError(f"{what}: channel(s) {missing} not in the data; have {sorted(data)}")
        cols = [np.asarray(data[n], dtype=float).reshape(-1) for n in names]
        if len({c.shape[0] for c in cols}) != 1:
            raise DataError(f"{what}: channels have different lengths")
        return np.column_stack(cols)
    arr = np.asarray(data, dtype=float)
    if arr.ndim == 1 and len(names) == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] != len(names):
        hint = " — channels first?" if arr.ndim == 2 and arr.shape[0] == len(names) else ""
        raise DataError(f"{what} must have shape (n_samples, {len(names)}); got {arr.shape}{hint}")
    return arr


def _check_finite(arr: np.ndarray, names: Sequence[str], what: str) -> None:
    bad = [names[j] for j in range(arr.shape[1]) if not np.all(np.isfinite(arr[:, j]))]
    if bad:
        raise DataError(f"{what} contain NaN or inf in channel(s) {bad}")
