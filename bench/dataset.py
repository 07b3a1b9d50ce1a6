"""Recorded datasets: a named ``(n_samples, n_channels)`` array with its provenance, and its files.

Two file formats, chosen by the extension:

``.csv``
    first line ``# enginebench-metadata: {json}``, second line the channel names, then one row per
    sample with every float written by ``repr`` (shortest round-trip form), so reading gives back the
    exact bits.
``.parquet``
    one float64 column per channel; the metadata JSON under the schema metadata key
    ``enginebench-metadata`` (needs pyarrow).
``.mf4``
    ASAM MDF4, one channel group of float64 channels with their units, ``time`` as the master
    channel, the metadata JSON in the header comment (needs asammdf; :mod:`bench.mdf`).

Recordings from elsewhere (a plain CSV or text file with a header row, a Parquet file without the
metadata key, an MDF4 / MDF3 file from a logger) are read by :func:`read_recording`, which hands
enginebench's own files to :func:`read_dataset` unchanged.

Writes are atomic: the file is written to a temporary name in the target directory and moved into
place with ``os.replace``; on any failure the temporary file is removed and the target is untouched.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import types
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OutputError

__all__ = ["Dataset", "read_dataset", "read_recording", "RecordingError", "parse_rename",
           "TIME_NAMES", "check_output_path", "atomic_write", "FORMATS", "METADATA_KEY"]

FORMATS: tuple[str, ...] = (".csv", ".parquet", ".mf4")
METADATA_KEY = "enginebench-metadata"
_CSV_PREFIX = f"# {METADATA_KEY}: "
# numpy's loadtxt on a file without rows ("Empty input file" before numpy 1.23)
_NO_ROWS_WARNING = r"(loadtxt: input contained no data|Empty input file)"


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Dataset:
    """A recorded run.

    Attributes
    ----------
    channels : tuple of str
        Column names, ``n_channels`` of them, unique.
    data : (n_samples, n_channels) ndarray of float64
        Time first; read-only.
    metadata : Mapping[str, Any]
        JSON-serialisable provenance (scenario text and name, seeds, FMU SHA-256, package version,
        creation command).
    """

    channels: tuple[str, ...]
    data: np.ndarray
    metadata: Mapping[str, Any]

    def __post_init__(self) -> None:
        channels = tuple(self.channels)
        data = np.array(self.data, dtype=np.float64, order="C", copy=True)
        if data.ndim != 2 or data.shape[1] != len(channels):
            raise ValueError(f"data must have shape (n_samples, {len(channels)}); got "
                             f"{data.shape}")
        if len(set(channels)) != len(channels):
            raise ValueError(f"channel names must be unique; got {channels}")
        try:
            meta = json.loads(json.dumps(dict(self.metadata)))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"metadata must be JSON-serialisable: {exc}") from None
        data.setflags(write=False)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "metadata", types.MappingProxyType(meta))

    @property
    def n_samples(self) -> int:
        return self.data.shape[0]

    def column(self, name: str) -> np.ndarray:
        """The ``(n_samples,)`` column ``name``."""
        try:
            return self.data[:, self.channels.index(name)]
        except ValueError:
            raise KeyError(f"no channel {name!r}; channels: {', '.join(self.channels)}") from None

    def constant_channels(self, names: Sequence[str]) -> list[str]:
        """The channels of ``names`` that do not vary over the dataset.

        Constant: ``ptp == 0``, or a standard deviation ``<= 1e-12 max(1, |mean|)`` (round-off of
        a held value; the test the identification applies to each input term).
        """
        out = []
        for c in names:
            x = self.column(c)
            if np.ptp(x) == 0 or np.std(x) <= 1e-12 * max(1.0, abs(float(np.mean(x)))):
                out.append(c)
        return out

    def summary(self) -> str:
        """A few lines: size, provenance and per-channel min / mean / max."""
        m = self.metadata
        lines = [f"Dataset {m.get('scenario_name', '?')!r}: {self.n_samples} samples x "
                 f"{len(self.channels)} channels, seed {m.get('seed', '?')}, "
                 f"injection {m.get('injection', '?')}"]
        if self.n_samples:
            lo, mean, hi = (np.nanmin(self.data, 0), np.nanmean(self.data, 0),
                            np.nanmax(self.data, 0))
            width = max(len(c) for c in self.channels)
            lines += [f"  {c:<{width}}  min {a:12.6g}  mean {b:12.6g}  max {d:12.6g}"
                      for c, a, b, d in zip(self.channels, lo, mean, hi)]
        return "\n".join(lines)

    def identical(self, other: Dataset) -> bool:
        """Same channels and bit-identical data (NaNs included); metadata is not compared."""
        return (self.channels == other.channels and self.data.shape == other.data.shape
                and bool(np.array_equal(self.data.view(np.uint64), other.data.view(np.uint64))))

    def write(self, path: str | Path, *, units: Mapping[str, str] | None = None) -> Path:
        """Write atomically as ``.csv``, ``.parquet`` or ``.mf4`` (by the extension of ``path``).

        Parameters
        ----------
        path : str or Path
        units : mapping of str to str, optional
            Channel -> unit, written with the channels of an ``.mf4`` (default: the metadata's
            ``units``, as a recording read from MDF has them); CSV and Parquet have no units.

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        OutputError
            Unknown extension, missing or unwritable directory, or a failed write (nothing is left
            behind).
        """
        p = check_output_path(path)
        suffix = p.suffix.lower()
        if suffix == ".mf4":
            from .mdf import write_mdf

            atomic_write(p, lambda tmp: write_mdf(self, tmp, units))
            return p
        writer = _write_csv if suffix == ".csv" else _write_parquet
        atomic_write(p, lambda tmp: writer(self, tmp))
        return p


def check_output_path(path: str | Path) -> Path:
    """Check, before any work, that a dataset can be written to ``path``.

    Returns
    -------
    Path

    Raises
    ------
    OutputError
    """
    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise OutputError(f"{p}: unknown dataset extension {p.suffix or '(none)'!r}; use one of "
                          f"{', '.join(FORMATS)}")
    if p.suffix.lower() == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise OutputError(f"{p}: writing parquet needs pyarrow "
                              "(pip install 'enginebench[parquet]')") from None
    if p.suffix.lower() == ".mf4":
        from .mdf import require_asammdf

        require_asammdf(p, "writing", OutputError)
    return check_writable(p, OutputError)


def check_writable(p: Path, error: type[Exception]) -> Path:
    """Check, before any work, that a file can be created at ``p`` (any kind of output).

    Raises ``error`` naming the path: a directory in the way, a missing or
    unwritable directory, or a file system that refuses new files.
    """
    parent = p.parent
    if p.is_dir():
        raise error(f"{p}: is a directory")
    if not parent.is_dir():
        raise error(f"{p}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise error(f"{p}: directory {str(parent)!r} is not writable")
    # os.access says yes to root everywhere; creating the temporary file is the real test
    # (read-only mounts, /proc, quotas), done now so that no work is wasted on a doomed write.
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=f".{p.name}.", suffix=".tmp")
    except OSError as exc:
        raise error(f"{p}: cannot write: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)
    return p


def atomic_write(path: str | Path, write: Callable[[str], None], *, what: str = "",
                 make_parent: bool = False) -> Path:
    """Write ``path`` through ``write(tmp)`` on a temporary file in its directory, then rename.

    Readers (another run sharing a cache) see the old file or the new one, never half of one; a
    failed write leaves nothing behind.  The file gets the mode ``open`` would give it (the
    existing file's, else 0666 minus the umask), not ``mkstemp``'s 0600.

    Parameters
    ----------
    path : str or Path
    write : callable
        ``write(tmp_path)`` writes the whole content to ``tmp_path``.
    what : str
        Named in the error message (``cannot write the cache``).
    make_parent : bool
        Create the directory first.

    Raises
    ------
    OutputError
        The directory cannot be created or written, or the write fails (naming the path).
    """
    path = Path(path)
    label = f"cannot write {what}" if what else "cannot write"
    try:
        if make_parent:
            path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.",
                                   suffix=f".tmp{path.suffix}")
    except OSError as exc:
        raise OutputError(f"{path}: {label}: {exc.strerror or exc}") from None
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _file_mode(path))  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"{path}: {label}: {exc.strerror or exc}") from None
        raise
    return path


def _file_mode(path: Path) -> int:
    """The existing file's mode, else 0666 minus the umask (what ``open`` would give)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _metadata_json(ds: Dataset) -> str:
    return json.dumps(dict(ds.metadata), sort_keys=True, ensure_ascii=True, allow_nan=False)


def _write_csv(ds: Dataset, tmp: str) -> None:
    with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(_CSV_PREFIX + _metadata_json(ds) + "\n")
        fh.write(",".join(ds.channels) + "\n")
        rows = ds.data.tolist()
        for start in range(0, len(rows), 8192):
            fh.write("".join(",".join(map(repr, row)) + "\n" for row in rows[start:start + 8192]))


def _write_parquet(ds: Dataset, tmp: str) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({name: ds.data[:, i] for i, name in enumerate(ds.channels)})
    table = table.replace_schema_metadata({METADATA_KEY: _metadata_json(ds)})
    pq.write_table(table, tmp)


def read_dataset(path: str | Path) -> Dataset:
    """Read a dataset written by :meth:`Dataset.write`.

    Parameters
    ----------
    path : str or Path
        ``.csv``, ``.parquet`` or ``.mf4``.

    Returns
    -------
    Dataset
        Bit-identical to the one written, metadata included.

    Raises
    ------
    OutputError
        Missing file, unknown extension, not an enginebench dataset, or a file without channels
        (no channel row).  A file with channels but no rows gives ``n_samples == 0``.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in FORMATS:
        raise OutputError(f"{p}: unknown dataset extension {p.suffix or '(none)'!r}; use one of "
                          f"{', '.join(FORMATS)}")
    if not p.is_file():
        raise OutputError(f"{p}: no such dataset file")
    if suffix == ".mf4":
        from .mdf import read_own_mdf

        ds = read_own_mdf(p)
        if ds is None:
            raise OutputError(f"{p}: not an enginebench dataset: no {METADATA_KEY!r} in the MDF "
                              "header comment")
        return ds
    try:
        return _read_csv(p) if suffix == ".csv" else _read_parquet(p)
    except (ValueError, KeyError) as exc:
        raise OutputError(f"{p}: not an enginebench dataset: {exc}") from None


def _read_csv(p: Path) -> Dataset:
    with open(p, encoding="utf-8") as fh:
        first = fh.readline()
        if not first.startswith(_CSV_PREFIX):
            raise ValueError(f"first line does not start with {_CSV_PREFIX.strip()!r}")
        metadata = json.loads(first[len(_CSV_PREFIX):])
        header = fh.readline().rstrip("\r\n")
        if not header.strip():
            raise OutputError(f"{p}: no channel row after the metadata line (an empty dataset)")
        channels = tuple(header.split(","))
        with warnings.catch_warnings():
            # a header-only file is an empty dataset (n_samples = 0), not a problem to warn of
            warnings.filterwarnings("ignore", message=_NO_ROWS_WARNING, category=UserWarning)
            data = np.loadtxt(fh, delimiter=",", dtype=np.float64, ndmin=2)
    if data.size == 0:
        data = data.reshape(0, len(channels))
    return Dataset(channels=channels, data=data, metadata=metadata)


def _read_parquet(p: Path) -> Dataset:
    import pyarrow.parquet as pq

    table = pq.read_table(p)
    raw = (table.schema.metadata or {}).get(METADATA_KEY.encode())
    if raw is None:
        raise KeyError(f"no {METADATA_KEY!r} in the parquet schema metadata")
    channels = tuple(table.column_names)
    if not channels:
        raise OutputError(f"{p}: no channels (an empty dataset)")
    data = np.column_stack([table.column(c).to_numpy() for c in channels])
    return Dataset(channels=channels, data=data, metadata=json.loads(raw))


# --- recordings from elsewhere -----------------------------------------------------------------

#: Column names taken as the time column of a plain recording, in this order.
TIME_NAMES: tuple[str, ...] = ("time", "t", "Time", "timestamp")
#: Extensions read as delimited text.
TEXT_FORMATS: tuple[str, ...] = (".csv", ".txt", ".dat", ".tsv")
_DELIMITERS = {"tab": "\t", "whitespace": None, "space": None, ",": ",", ";": ";", "\t": "\t"}


class RecordingError(OutputError, ValueError):
    """A recording that cannot be read as asked (the message names the file, line and channel)."""


def parse_rename(pairs: Sequence[str]) -> dict[str, str]:
    """``["Lambda1:afr", ...]`` -> ``{"Lambda1": "afr", ...}``; rejects malformed and repeated."""
    out: dict[str, str] = {}
    for text in pairs:
        old, sep, new = text.partition(":")
        old, new = old.strip(), new.strip()
        if not sep or not old or not new:
            raise RecordingError(f"--rename: expected OLD:NEW; got {text!r}")
        if old in out:
            raise RecordingError(f"--rename: {old!r} renamed twice")
        out[old] = new
    return out


def read_recording(path: str | Path, *, time_column: str | None = None,
                   sample_time: float | None = None, delimiter: str | None = None,
                   decimal: str | None = None, columns: Sequence[str] | None = None,
                   rename: Mapping[str, str] | Sequence[str] = (),
                   drop_nan: bool = False, interpolate_gaps: bool = False,
                   channels: Sequence[str] | None = None,
                   resample: str | None = None) -> Dataset:
    """Read an enginebench dataset, or a plain recording from elsewhere.

    A file in enginebench's own format (a ``.csv`` whose first line is the metadata line, a
    ``.parquet`` with the metadata key, an ``.mf4`` with it in the header comment) is read by
    :func:`read_dataset`, bit-identical; the format options do not apply to it, ``rename``,
    ``drop_nan`` and ``interpolate_gaps`` do.  Any other ``.csv``, ``.txt``, ``.dat``, ``.tsv``
    is delimited text with a header row of channel names (or none, with ``columns``); any other
    ``.parquet`` gives one channel per numeric column; an ``.mf4`` / ``.mdf`` (MDF4 or MDF3)
    gives its channels resampled to one grid (:mod:`bench.mdf`, needs asammdf).

    Parameters
    ----------
    path : str or Path
    time_column : str, optional
        The time column [s] of a text or Parquet file, by its name in the file.  Default: the
        first of :data:`TIME_NAMES` present.  It becomes the channel ``time``; its steps must be
        uniform.  (An MDF file's time is each channel group's master channel.)
    sample_time : float, optional
        Sample time [s] of a text or Parquet recording without a time column (an error with
        one); of an MDF recording, the step of the grid it is resampled to (default: the
        slowest selected channel's).
    delimiter : str, optional
        ``","``, ``";"``, ``"tab"``, ``"whitespace"`` or another single character.  Default:
        sniffed from the first line (the most frequent of ``;``, tab, ``,``; else whitespace).
    decimal : {".", ","}, optional
        Default: ``","`` when the delimiter is not a comma and the first data line holds one.
    columns : sequence of str, optional
        Channel names of a file without a header row.
    rename : mapping or sequence of ``"OLD:NEW"``
        Channel renaming, applied after reading (``Lambda1:afr``); in an MDF file ``OLD`` may be
        ``NAME@GROUP``, which also picks that group's channel of a name found in several.
    drop_nan : bool
        Drop rows with a NaN or empty cell instead of raising; the time steps over the dropped
        rows are then whole multiples of the sample time.
    interpolate_gaps : bool
        Go on over NaN / empty cells and missing samples instead of raising: interior NaN runs
        of a channel are interpolated linearly in time; rows before the last channel's first
        value and after the first channel's last value are dropped (nothing is extrapolated);
        missing time stamps (a step of ``k`` whole sample times) get the ``k - 1`` rows back,
        every channel interpolated linearly.  MDF: the same per channel at its own times,
        before resampling.  Not with ``drop_nan``.
    channels : sequence of str, optional
        The channels a caller needs, by their names after ``rename``.  An MDF recording reads
        only these (and says which are missing); the other formats read every column.
    resample : {'hold', 'linear'}, optional
        How an MDF recording's channels are brought to the grid (default ``hold``); only for
        MDF.

    Returns
    -------
    Dataset
        A plain recording's metadata: ``source``, ``format``, ``sample_time``, ``time_column``,
        ``rename``, ``dropped_rows`` (and ``delimiter``, ``decimal`` for text;
        ``interpolated_cells``, ``filled_rows``, ``trimmed_rows`` with ``interpolate_gaps``; for
        MDF see :func:`bench.mdf.read_plain_mdf`: ``units``, ``resample``, ``groups``, ...).

    Raises
    ------
    RecordingError
        One line naming the file, and where it applies the line (``line N``, from 1, as an
        editor numbers them) or time, and the channel.
    """
    from .mdf import MDF_SUFFIXES, read_own_mdf, read_plain_mdf

    p = Path(path)
    renaming = dict(rename) if isinstance(rename, Mapping) else parse_rename(rename)
    suffix = p.suffix.lower()
    known = TEXT_FORMATS + (".parquet",) + MDF_SUFFIXES
    if suffix not in known:
        raise RecordingError(f"{p}: unknown dataset extension {p.suffix or '(none)'!r}; use "
                             f"one of {', '.join(known)}")
    if not p.is_file():
        raise RecordingError(f"{p}: no such dataset file")
    if drop_nan and interpolate_gaps:
        raise RecordingError("give --drop-nan or --interpolate-gaps, not both")
    mdf = suffix in MDF_SUFFIXES
    if resample is not None and not mdf:
        raise RecordingError(f"{p}: --resample is for MDF recordings (.mf4, .mdf); this file "
                             "has one time axis")
    if mdf and time_column is not None:
        raise RecordingError(f"{p}: --time-column is for text and Parquet files; an MDF file's "
                             "time is each channel group's master channel")
    if mdf:
        ds = read_own_mdf(p)  # None: an MDF file from elsewhere
    else:
        ds = read_dataset(p) if _is_own_format(p, suffix) else None
    if ds is not None:
        own = ds.metadata.get("sample_time")
        if sample_time is not None and not (own is not None and
                                            math.isclose(float(own), sample_time, rel_tol=1e-9)):
            raise RecordingError(
                f"{p}: an enginebench dataset, sampled at "
                f"{'an unrecorded sample time' if own is None else f'{float(own):g} s'}, is read "
                f"as it is; --sample-time {sample_time:g} is for recordings without a time column "
                "and for resampling MDF recordings from elsewhere")
        if renaming:
            ds = Dataset(channels=_renamed(ds.channels, renaming, p), data=ds.data,
                         metadata={**ds.metadata, "rename": renaming})
        if drop_nan:
            keep = ~np.isnan(ds.data).any(axis=1)
            if not keep.all():
                ds = Dataset(channels=ds.channels, data=ds.data[keep],
                             metadata={**ds.metadata, "dropped_rows": int((~keep).sum())})
        if interpolate_gaps and np.isnan(ds.data).any():
            tcol = "time" if "time" in ds.channels else None
            data, _, trimmed = _trim_nan_edges(p, ds.channels, ds.data, None, tcol)
            data, cells, _ = _fill_gaps(data, None if tcol is None else
                                        ds.channels.index(tcol), None)
            ds = Dataset(channels=ds.channels, data=data,
                         metadata={**ds.metadata, "interpolated_cells": cells,
                                   "trimmed_rows": trimmed})
        return ds
    if mdf:
        return read_plain_mdf(p, channels=channels, sample_time=sample_time,
                              resample_method=resample, rename=renaming, drop_nan=drop_nan,
                              interpolate_gaps=interpolate_gaps)
    if suffix == ".parquet":
        names, data, lines, meta = _read_plain_parquet(p)
    else:
        names, data, lines, meta = _read_text(p, delimiter, decimal, columns)
    return _finish(p, names, data, lines, meta, time_column=time_column,
                   sample_time=sample_time, rename=renaming, drop_nan=drop_nan,
                   interpolate_gaps=interpolate_gaps)


def _is_own_format(p: Path, suffix: str) -> bool:
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        try:
            md = pq.read_schema(p).metadata or {}
        except Exception as exc:  # pyarrow raises its own ArrowInvalid on a non-parquet file
            raise RecordingError(f"{p}: not a parquet file: {' '.join(str(exc).split())}"
                                 ) from None
        return METADATA_KEY.encode() in md
    if suffix != ".csv":
        return False
    with open(p, encoding="utf-8", errors="replace") as fh:
        return fh.readline().startswith(_CSV_PREFIX)


def _renamed(channels: Sequence[str], renaming: Mapping[str, str], p: Path) -> tuple[str, ...]:
    missing = [old for old in renaming if old not in channels]
    if missing:
        raise RecordingError(f"{p}: --rename: no channel(s) {missing}; channels: "
                             f"{', '.join(channels)}")
    out = tuple(renaming.get(c, c) for c in channels)
    dup = sorted({c for c in out if out.count(c) > 1})
    if dup:
        raise RecordingError(f"{p}: --rename gives two channels the name(s) {dup}")
    return out


def _split(line: str, delim: str | None) -> list[str]:
    return line.split() if delim is None else [c.strip().strip('"') for c in line.split(delim)]


def _read_text(p: Path, delimiter: str | None, decimal: str | None,
               columns: Sequence[str] | None):
    """Names, ``(n, k)`` float data, the file line of each row (from 1), metadata."""
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{p}: not UTF-8 text (byte {exc.start})") from None
    lines = text.splitlines()
    first = 0
    while first < len(lines) and (not lines[first].strip()
                                  or lines[first].lstrip().startswith("#")):
        first += 1  # blank and comment lines before the header
    if first == len(lines):
        raise RecordingError(f"{p}: no header row and no data (an empty file)")
    head = lines[first]
    if delimiter is None:
        counts = {d: head.count(d) for d in (";", "\t", ",")}
        best = max(counts, key=counts.get)
        delim = best if counts[best] else None
    elif delimiter in _DELIMITERS:
        delim = _DELIMITERS[delimiter]
    elif len(delimiter) == 1 and delimiter not in ".-+0123456789eE":
        delim = delimiter
    else:
        raise RecordingError(f"--delimiter: expected ',', ';', 'tab', 'whitespace' or one "
                             f"character; got {delimiter!r}")
    if delim == " ":
        delim = None  # runs of spaces are one separator
    if columns is not None:
        names = [str(c) for c in columns]
        body_start = first
    else:
        names = _split(head, delim)
        body_start = first + 1
        if all(_is_number(c) for c in names if c):
            raise RecordingError(f"{p}: line {first + 1}: the first row is numbers, not channel "
                                 "names; a file without a header row needs --columns NAME,...")
    if any(not c for c in names) or len(set(names)) != len(names):
        raise RecordingError(f"{p}: line {first + 1}: channel names must be non-empty and "
                             f"unique; got {names}")
    sample = next((ln for ln in lines[body_start:] if ln.strip()), "")
    if decimal is None:
        decimal = "," if delim != "," and "," in sample else "."
    if decimal not in (".", ","):
        raise RecordingError(f"--decimal: expected '.' or ','; got {decimal!r}")
    if decimal == "," and delim == ",":
        raise RecordingError(f"{p}: decimal comma and comma delimiter; pass --delimiter")
    rows = [i for i in range(body_start, len(lines)) if lines[i].strip()]
    k = len(names)
    data = _parse_fast(lines, rows, delim, decimal, k)
    if data is None:
        data = _parse_slow(p, lines, rows, delim, decimal, names)
    meta = {"format": "text", "delimiter": "whitespace" if delim is None else delim,
            "decimal": decimal}
    return names, data, np.asarray(rows) + 1, meta


def _is_number(s: str) -> bool:
    try:
        float(s.replace(",", "."))
    except ValueError:
        return False
    return True


def _parse_fast(lines, rows, delim, decimal, k) -> np.ndarray | None:
    """All rows at once (``np.fromstring`` on the whole body); None when anything is off."""
    body = [lines[i] for i in rows]
    if delim is not None:
        if any(ln.count(delim) != k - 1 for ln in body):
            return None
        joined = "\n".join(body)
        if '"' in joined:
            return None
        joined = joined.replace(delim, " ")
    else:
        joined = "\n".join(body)
    if decimal == ",":
        joined = joined.replace(",", ".")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", DeprecationWarning)
            flat = np.fromstring(joined, dtype=np.float64, sep=" ")
    except (ValueError, DeprecationWarning):
        return None
    if flat.size != len(body) * k:
        return None
    return flat.reshape(len(body), k)


def _parse_slow(p: Path, lines, rows, delim, decimal, names) -> np.ndarray:
    """Row by row, to say which line and channel are wrong; empty cells are NaN."""
    k = len(names)
    out = np.empty((len(rows), k))
    for r, i in enumerate(rows):
        cells = _split(lines[i], delim)
        if delim is not None and len(cells) == k + 1 and not cells[-1]:
            cells = cells[:-1]  # a trailing delimiter
        if len(cells) != k:
            raise RecordingError(f"{p}: line {i + 1}: expected {k} cells ({', '.join(names)}); "
                                 f"got {len(cells)}")
        for j, c in enumerate(cells):
            c = c.strip().strip('"')
            if not c:
                out[r, j] = np.nan
                continue
            try:
                out[r, j] = float(c.replace(",", ".") if decimal == "," else c)
            except ValueError:
                raise RecordingError(f"{p}: line {i + 1}: channel {names[j]!r}: not a number: "
                                     f"{c!r}") from None
    return out


def _read_plain_parquet(p: Path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(p)
    names = list(table.column_names)
    if not names:
        raise RecordingError(f"{p}: no channels (an empty dataset)")
    cols = []
    for name in names:
        col = table.column(name)
        if pa.types.is_integer(col.type) or pa.types.is_floating(col.type) \
                or pa.types.is_boolean(col.type):
            cols.append(col.to_numpy(zero_copy_only=False).astype(np.float64))
            continue
        values = col.to_pylist()
        x = np.empty(len(values))
        for r, v in enumerate(values):
            try:
                x[r] = np.nan if v is None else float(v)
            except (TypeError, ValueError):
                raise RecordingError(f"{p}: row {r} (from 0): channel {name!r}: not a number: "
                                     f"{v!r}") from None
        cols.append(x)
    data = np.column_stack(cols) if cols[0].size else np.empty((0, len(names)))
    # parquet has no lines; rows are named from 0 as "row N"
    return names, data, None, {"format": "parquet"}


def _where(lines: np.ndarray | None, r: int) -> str:
    return f"row {r} (from 0)" if lines is None else f"line {int(lines[r])}"


def _finish(p: Path, names: list[str], data: np.ndarray, lines, meta: dict, *,
            time_column, sample_time, rename, drop_nan, interpolate_gaps) -> Dataset:
    """Time column, NaN rows, time checks, gaps and renaming of a plain recording."""
    if time_column is not None:
        if time_column not in names:
            raise RecordingError(f"{p}: --time-column: no column {time_column!r}; columns: "
                                 f"{', '.join(names)}")
        tcol = time_column
    else:
        tcol = next((n for n in TIME_NAMES if n in names), None)
    if tcol is not None and sample_time is not None:
        raise RecordingError(f"{p}: has the time column {tcol!r}; --sample-time is for a "
                             "recording without one")
    if tcol is None and sample_time is None:
        raise RecordingError(f"{p}: no time column ({', '.join(TIME_NAMES)}); name it with "
                             "--time-column, or give --sample-time SECONDS")
    if sample_time is not None and not (math.isfinite(sample_time) and sample_time > 0):
        raise RecordingError(f"--sample-time: expected a positive number; got {sample_time}")
    if data.shape[0] == 0:
        raise RecordingError(f"{p}: no data rows")
    bad = np.isnan(data)
    dropped = 0
    counts: dict[str, int] = {}
    if bad.any():
        if drop_nan:
            keep = ~bad.any(axis=1)
            dropped = int((~keep).sum())
            data = data[keep]
            if lines is not None:
                lines = lines[keep]
            if data.shape[0] == 0:
                raise RecordingError(f"{p}: every row has a NaN or empty cell (--drop-nan)")
        elif interpolate_gaps:
            data, lines, counts["trimmed_rows"] = _trim_nan_edges(p, names, data, lines, tcol)
        else:
            r, j = (int(v) for v in np.argwhere(bad)[0])
            raise RecordingError(f"{p}: {_where(lines, r)}: channel {names[j]!r} is NaN or empty "
                                 f"({int(bad.any(axis=1).sum())} such row(s)); pass --drop-nan to "
                                 "drop them, or --interpolate-gaps to interpolate over them")
    if np.isinf(data).any():
        r, j = (int(v) for v in np.argwhere(np.isinf(data))[0])
        raise RecordingError(f"{p}: {_where(lines, r)}: channel {names[j]!r} is infinite")
    if tcol is not None:
        sample_time = _check_time(p, data[:, names.index(tcol)], lines, tcol,
                                  gaps=dropped > 0 or interpolate_gaps)
    if interpolate_gaps:
        data, cells, filled = _fill_gaps(data, None if tcol is None else names.index(tcol),
                                         sample_time if tcol is not None else None)
        counts = {"interpolated_cells": cells, "filled_rows": filled,
                  "trimmed_rows": counts.get("trimmed_rows", 0)}
    if tcol is not None:
        names = ["time" if n == tcol else n for n in names]
        if names.count("time") > 1:
            raise RecordingError(f"{p}: time column {tcol!r} and another column 'time'; name "
                                 "the time column with --time-column")
    rename = {k: v for k, v in rename.items()}
    if tcol is not None and tcol in rename:
        rename.pop(tcol)
    channels = _renamed(names, rename, p)
    meta = {"source": str(p), **meta, "sample_time": sample_time, "time_column": tcol,
            "rename": rename, "dropped_rows": dropped, **counts}
    return Dataset(channels=channels, data=data, metadata=meta)


def _check_time(p: Path, t: np.ndarray, lines, name: str, *, gaps: bool) -> float:
    """The sample time of a time column: increasing, no repeats, uniform steps."""
    if t.size < 2:
        raise RecordingError(f"{p}: time column {name!r}: one row; no sample time")
    steps = np.diff(t)
    back = np.flatnonzero(steps < 0)
    if back.size:
        r = int(back[0]) + 1
        raise RecordingError(f"{p}: {_where(lines, r)}: time column {name!r} goes backwards "
                             f"({t[r - 1]:.10g} to {t[r]:.10g} s); sort the recording")
    dup = np.flatnonzero(steps == 0)
    if dup.size:
        r = int(dup[0]) + 1
        raise RecordingError(f"{p}: {_where(lines, r)}: time column {name!r} repeats the time "
                             f"stamp {t[r]:.10g} s of the row before ({dup.size} repeat(s))")
    dt = float(np.median(steps))
    k = np.rint(steps / dt) if gaps else 1.0
    off = np.flatnonzero(~(np.abs(steps - k * dt) <= 1e-6 * dt * np.maximum(k, 1)) | (k < 1))
    if off.size:
        r = int(off[0]) + 1
        whole = round(steps[r - 1] / dt)
        hint = (f"; a step of {whole} sample times ({whole - 1} missing time stamp(s)) is filled "
                "by linear interpolation with --interpolate-gaps"
                if not gaps and whole >= 2
                and abs(steps[r - 1] - whole * dt) <= 1e-6 * dt * whole else "")
        raise RecordingError(f"{p}: {_where(lines, r)}: time column {name!r}: non-uniform step "
                             f"{steps[r - 1]:.7g} s (time {t[r - 1]:.10g} to {t[r]:.10g} s), the "
                             f"median step is {dt:.7g} s; resample to a uniform grid{hint}")
    # the mean step is the better estimate of a uniform grid written with rounded time stamps
    # the mean step, to 12 digits: time stamps written as 0.01 * k give 0.01, not 0.01 + 1 ulp
    return float(f"{(t[-1] - t[0]) / (k.sum() if gaps else t.size - 1):.12g}")


def _trim_nan_edges(p: Path, names: Sequence[str], data: np.ndarray, lines, tcol: str | None):
    """``--interpolate-gaps``, first half: the rows before every channel has a value and after
    one has its last dropped (nothing is extrapolated); a NaN time stamp is an error.

    Returns the data, their lines and the number of rows dropped.
    """
    valid = ~np.isnan(data)
    if tcol is not None:
        jt = list(names).index(tcol)
        if not valid[:, jt].all():
            r = int(np.flatnonzero(~valid[:, jt])[0])
            raise RecordingError(f"{p}: {_where(lines, r)}: time column {tcol!r} is NaN or "
                                 "empty; --interpolate-gaps fills channels, not time stamps "
                                 "(--drop-nan drops the row)")
    never = [c for c, ok in zip(names, valid.any(axis=0)) if not ok]
    if never:
        raise RecordingError(f"{p}: channel(s) {never} are NaN or empty on every row; nothing "
                             "to interpolate from (--interpolate-gaps)")
    n = data.shape[0]
    first = int(np.max(np.argmax(valid, axis=0)))
    last = int(np.min(n - 1 - np.argmax(valid[::-1], axis=0)))
    if first > last:
        raise RecordingError(f"{p}: no row range in which every channel has a value "
                             "(--interpolate-gaps interpolates inside one, never beyond)")
    keep = slice(first, last + 1)
    return data[keep], None if lines is None else lines[keep], n - (last - first + 1)


def _fill_gaps(data: np.ndarray, jt: int | None, sample_time: float | None
               ) -> tuple[np.ndarray, int, int]:
    """``--interpolate-gaps``, second half: interior NaN cells and missing rows, linearly.

    Parameters
    ----------
    data : (n, k) ndarray
        No NaN in the first and last row (:func:`_trim_nan_edges`); the time column ``jt``
        (None: rows are equally spaced) strictly increasing.
    jt : int or None
    sample_time : float or None
        With a time column: a step of ``m`` whole sample times gets ``m - 1`` rows at
        ``t_a + j (t_b - t_a) / m``.

    Returns
    -------
    data : (n', k) ndarray
        Every channel ``numpy.interp`` of its non-NaN values over the time of all rows; the
        rows there were keep their values bit for bit.
    cells : int
        NaN cells interpolated.
    filled : int
        Rows added.
    """
    t = data[:, jt] if jt is not None else np.arange(data.shape[0], dtype=np.float64)
    nan = np.isnan(data)
    cells = int(nan.sum())
    new_t = np.empty(0)
    if jt is not None and sample_time is not None and data.shape[0] > 1:
        steps = np.diff(t)
        m = np.rint(steps / sample_time).astype(np.int64)
        at = np.flatnonzero(m >= 2)
        if at.size:
            new_t = np.concatenate([t[a] + (t[a + 1] - t[a]) * np.arange(1, m[a]) / m[a]
                                    for a in at])
    if not cells and not new_t.size:
        return data, 0, 0
    all_t = np.concatenate([t, new_t])
    order = np.argsort(all_t, kind="stable")
    out = np.empty((all_t.size, data.shape[1]))
    for j in range(data.shape[1]):
        if j == jt:
            out[:, j] = all_t
            continue
        ok = ~nan[:, j]
        col = np.interp(all_t, t[ok], data[ok, j])
        col[:t.size][ok] = data[ok, j]  # the recorded values exactly
        out[:, j] = col
    return out[order], cells, int(new_t.size)
