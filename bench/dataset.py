"""Recorded datasets: a named ``(n_samples, n_channels)`` array with its provenance, and its files.

Two file formats, chosen by the extension:

``.csv``
    first line ``# enginebench-metadata: {json}``, second line the channel names, then one row per
    sample with every float written by ``repr`` (shortest round-trip form), so reading gives back the
    exact bits.
``.parquet``
    one float64 column per channel; the metadata JSON under the schema metadata key
    ``enginebench-metadata`` (needs pyarrow).

Writes are atomic: the file is written to a temporary name in the target directory and moved into
place with ``os.replace``; on any failure the temporary file is removed and the target is untouched.
"""

from __future__ import annotations

import json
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

__all__ = ["Dataset", "read_dataset", "check_output_path", "atomic_write", "FORMATS", "METADATA_KEY"]

FORMATS: tuple[str, ...] = (".csv", ".parquet")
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

    def write(self, path: str | Path) -> Path:
        """Write atomically as ``.csv`` or ``.parquet`` (by the extension of ``path``).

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
        writer = _write_csv if p.suffix.lower() == ".csv" else _write_parquet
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
        ``.csv`` or ``.parquet``.

    Returns
    -------
    Dataset
        Bit-identical to the one written.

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
