"""ASAM MDF recordings (MDF4 ``.mf4``; MDF3 or MDF4 ``.mdf``) in and out, through asammdf.

The format code behind :mod:`bench.dataset` (one reader: :func:`bench.dataset.read_recording`).
ASAM MDF is what automotive data loggers write; asammdf (an optional dependency, ``pip install
asammdf``) is imported inside the functions that need it, so the rest of the bench runs without.

enginebench's own MDF4 file (:func:`write_mdf`, ``Dataset.write("run.mf4")``)
    one channel group; its master channel is the dataset's ``time`` column when that is finite
    and strictly increasing (else ``sample index x sample time``, and ``time``, if present, is
    an ordinary channel); every other column one float64 channel with its unit; the header
    comment's text is the JSON ``{"enginebench-metadata": {...}, "channels": [...], "master":
    "time" | null}``.  Read back by :func:`read_own_mdf`, bit-identical, metadata included.

A recording from elsewhere (:func:`read_plain_mdf`)
    channels picked by name (the ones a command needs, else every numeric 1-D channel), each
    checked (time strictly increasing, no gaps, no NaN, unless asked to go on) and resampled to
    one uniform grid:

    - the grid starts where every selected channel has data (the latest first sample) and ends
      where the first of them stops; its step is ``sample_time``, default the slowest selected
      channel's step (its mean step over whole sample times, to 12 significant digits);
    - ``hold`` (default): the latest sample at or before each grid time (zero-order hold; the
      value a logger or ECU had at that time, causal, and a channel already on the grid comes
      through bit for bit); ``linear``: linear interpolation between the samples either side
      (uses the next sample: half a sample of look-ahead);  no anti-alias filter either way;
    - a grid time within ``1e-9`` of the step of a sample's time stamp is that sample's time;
    - a step in a channel's time stamps over :data:`GAP_FACTOR` times its median step is a gap
      (missing samples): an error, or with ``interpolate_gaps`` the missing samples are put
      back, ``round(step / median) - 1`` of them evenly spaced, by linear interpolation, before
      resampling; NaN samples (or samples flagged invalid): an error, or with
      ``interpolate_gaps`` interior runs interpolated linearly in time and leading / trailing
      runs dropped (the grid then starts later / ends earlier), or with ``drop_nan`` the grid
      rows that come out NaN are dropped.

    A name that is in more than one channel group is an error naming the groups, unless a
    ``--rename NAME@GROUP:NEW`` picks one instance (group numbers from 0, as asammdf counts;
    the other groups' instances are then left out unless renamed themselves).  The metadata
    has ``units`` (channel -> unit, ``time`` in s), ``resample``, ``sample_time``, ``groups``
    (channel -> group), ``start_time``, ``rename``, ``dropped_rows``, ``interpolated_samples``
    and ``filled_samples`` (per channel).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .dataset import METADATA_KEY, Dataset, RecordingError
from .errors import OutputError

__all__ = ["MDF_SUFFIXES", "RESAMPLE_METHODS", "DEFAULT_RESAMPLE", "GAP_FACTOR", "is_mdf_file",
           "require_asammdf", "write_mdf", "read_own_mdf", "read_plain_mdf", "resample"]

#: Extensions read as ASAM MDF (``.dat`` is text here, as many tools use it for tables).
MDF_SUFFIXES: tuple[str, ...] = (".mf4", ".mdf")
#: The resampling methods of :func:`resample`.
RESAMPLE_METHODS: tuple[str, ...] = ("hold", "linear")
DEFAULT_RESAMPLE = "hold"
#: A time step over this many median steps of its channel is a gap of missing samples.
GAP_FACTOR = 1.5
#: Grid times this close (relative to the grid step) to a sample's time stamp are that time.
_SNAP = 1e-9
# finalised MDF3/MDF4, and an MDF4 a logger did not finalise
_MAGIC = (b"MDF     ", b"UnFinMF ")
_MDF_VERSION = "4.10"
# names listed in a "no channel" message before "... (N in all)"
_LISTED = 20


def require_asammdf(p: Path, verb: str, error: type[Exception]) -> Any:
    """The ``asammdf`` module, or ``error`` naming ``p``: ``reading MDF needs asammdf: ...``."""
    try:
        import asammdf
    except ImportError:
        raise error(f"{p}: {verb} MDF needs asammdf: pip install asammdf") from None
    return asammdf


def is_mdf_file(p: Path) -> bool:
    """Whether ``p`` starts with an MDF identification block (``MDF     `` / ``UnFinMF ``)."""
    with open(p, "rb") as fh:
        return fh.read(8) in _MAGIC


@contextmanager
def _opened(p: Path):
    """The file as an ``asammdf.MDF``, closed afterwards; one-line errors for non-MDF files."""
    asammdf = require_asammdf(p, "reading", RecordingError)
    if not is_mdf_file(p):
        with open(p, "rb") as fh:
            head = fh.read(8)
        raise RecordingError(f"{p}: not an MDF file (it starts with {head!r}, not b'MDF     ')")
    try:
        mdf = asammdf.MDF(p)
    except Exception as exc:  # asammdf raises MdfException, struct and zlib errors on damage
        raise RecordingError(f"{p}: cannot read the MDF file: {' '.join(str(exc).split())}"
                             ) from None
    try:
        yield mdf
    finally:
        mdf.close()


# --- enginebench's own MDF4 -------------------------------------------------------------------

def _sample_step(ds: Dataset) -> float:
    st = ds.metadata.get("sample_time")
    return float(st) if isinstance(st, (int, float)) and math.isfinite(st) and st > 0 else 1.0


def write_mdf(ds: Dataset, tmp: str, units: Mapping[str, str] | None = None) -> None:
    """Write ``ds`` as enginebench's own MDF4 file at ``tmp`` (the caller renames it).

    Parameters
    ----------
    ds : Dataset
    tmp : str
        A path ending in ``.mf4`` (asammdf keeps it as given).
    units : mapping of str to str, optional
        Channel -> unit; default the metadata's ``units`` (a recording read from MDF), else none.
    """
    from asammdf import MDF, Signal

    if units is None:
        given = ds.metadata.get("units")
        units = dict(given) if isinstance(given, Mapping) else {}
    t = ds.column("time") if "time" in ds.channels else None
    usable = t is not None and len(ds.channels) > 1 and bool(np.isfinite(t).all()) \
        and bool((np.diff(t) > 0).all())
    master = "time" if usable else None
    timestamps = t if usable else np.arange(ds.n_samples, dtype=np.float64) * _sample_step(ds)
    signals = [Signal(np.ascontiguousarray(ds.data[:, j]), timestamps, name=c,
                      unit=str(units.get(c, "")))
               for j, c in enumerate(ds.channels) if c != master]
    header = {METADATA_KEY: dict(ds.metadata), "channels": list(ds.channels), "master": master}
    mdf = MDF(version=_MDF_VERSION)
    try:
        mdf.header.comment = json.dumps(header, sort_keys=True, ensure_ascii=True,
                                        allow_nan=False)
        if signals:
            mdf.append(signals, acq_name="enginebench", comment="enginebench dataset")
        written = mdf.save(tmp, overwrite=True, compression=0)
    finally:
        mdf.close()
    if Path(written).resolve() != Path(tmp).resolve():  # asammdf renames odd suffixes
        raise OutputError(f"{tmp}: asammdf wrote {written} instead")


def _header_text(mdf: Any) -> str:
    """The header comment's text (MDF4 wraps it in ``<HDcomment><TX>``; MDF3 is plain)."""
    raw = mdf.header.comment or ""
    if not raw.lstrip().startswith("<"):
        return raw
    try:
        root = ET.fromstring(raw)
    except ET.ParseError:
        return raw
    tx = root.find("TX") if root.tag != "TX" else root
    return (tx.text or "") if tx is not None else ""


def _own_header(mdf: Any) -> dict | None:
    text = _header_text(mdf).strip()
    if not text.startswith("{"):
        return None
    try:
        header = json.loads(text)
    except ValueError:
        return None
    if not isinstance(header, dict) or METADATA_KEY not in header:
        return None
    return header


def read_own_mdf(p: Path) -> Dataset | None:
    """enginebench's own MDF4 file, bit-identical to what was written; None for another MDF.

    Raises
    ------
    RecordingError
        asammdf missing, not an MDF file, unreadable, or a damaged enginebench header.
    """
    with _opened(p) as mdf:
        header = _own_header(mdf)
        if header is None:
            return None
        try:
            channels = [str(c) for c in header["channels"]]
            master = header["master"]
            metadata = header[METADATA_KEY]
            data_names = [c for c in channels if c != master]
            if not mdf.groups:
                n, columns = 0, {}
            else:
                sigs = mdf.select([(None, 0, i + 1) for i in range(len(data_names))])
                columns = {c: np.asarray(s.samples, dtype=np.float64)
                           for c, s in zip(data_names, sigs)}
                if master is not None:
                    columns[master] = np.asarray(mdf.get_master(0), dtype=np.float64)
                n = len(next(iter(columns.values()))) if columns else 0
            data = np.column_stack([columns[c] for c in channels]) if channels and n else \
                np.empty((n, len(channels)))
            return Dataset(channels=tuple(channels), data=data, metadata=metadata)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise RecordingError(f"{p}: damaged enginebench MDF header or channels: {exc}"
                                 ) from None


# --- recordings from elsewhere ----------------------------------------------------------------

def _group_label(mdf: Any, g: int) -> str:
    cg = mdf.groups[g].channel_group
    label = getattr(cg, "acq_name", "") or getattr(cg, "comment", "") or ""
    label = " ".join(str(label).split())
    return f"group {g} ({label!r})" if label and not label.startswith("<") else f"group {g}"


def _index(mdf: Any) -> dict[str, list[tuple[int, int]]]:
    """Channel name -> its (group, index) entries, master channels left out, in file order."""
    masters = dict(mdf.masters_db)
    out: dict[str, list[tuple[int, int]]] = {}
    for g, grp in enumerate(mdf.groups):
        for i, ch in enumerate(grp.channels):
            if masters.get(g) == i or getattr(ch, "channel_type", 0) in _master_types(mdf):
                continue
            out.setdefault(ch.name, []).append((g, i))
    return out


def _master_types(mdf: Any) -> tuple[int, ...]:
    # MDF4: 2 master, 3 virtual master; MDF3: 1 time master
    return (2, 3) if str(mdf.version).startswith("4") else (1,)


def _listing(names: Sequence[str]) -> str:
    shown = ", ".join(names[:_LISTED])
    return shown + (f", ... ({len(names)} in all)" if len(names) > _LISTED else "")


def _pick(p: Path, mdf: Any, index: dict, old: str, option: str) -> tuple[str, int, int]:
    """The one channel ``old`` (``NAME`` or ``NAME@GROUP``) names: (name, group, index)."""
    entries = index.get(old)
    name, group = old, None
    if entries is None:
        base, at, g = old.rpartition("@")
        if at and g.isdigit() and base in index:
            name, group = base, int(g)
            entries = [e for e in index[base] if e[0] == group]
            if not entries:
                raise RecordingError(f"{p}: {option}: no channel {base!r} in group {group}; it "
                                     f"is in {_groups_text(mdf, index[base])}")
        else:
            raise RecordingError(f"{p}: {option}: no channel {old!r}; channels: "
                                 f"{_listing(list(index))}")
    if len(entries) > 1:
        raise RecordingError(f"{p}: channel {name!r} is in {_groups_text(mdf, entries)}; pick "
                             f"one with --rename {name}@{entries[0][0]}:{name} (NAME@GROUP, "
                             "groups from 0)")
    return name, entries[0][0], entries[0][1]


def _groups_text(mdf: Any, entries: Sequence[tuple[int, int]]) -> str:
    labels = [_group_label(mdf, g) for g, _ in entries]
    return labels[0] if len(labels) == 1 else ", ".join(labels[:-1]) + " and " + labels[-1]


def _selection(p: Path, mdf: Any, index: dict, channels: Sequence[str] | None,
               rename: Mapping[str, str]) -> list[tuple[str, str, int, int]]:
    """(new name, file name, group, index) of each channel to read."""
    renamed: dict[tuple[int, int], str] = {}
    picked_names: set[str] = set()
    for old, new in rename.items():
        name, g, i = _pick(p, mdf, index, old, "--rename")
        if (g, i) in renamed:
            raise RecordingError(f"{p}: --rename: channel {name!r} of group {g} renamed twice")
        renamed[(g, i)] = new
        if old != name:
            picked_names.add(name)  # NAME@GROUP: the other groups' NAME are left out
    dup = sorted({n for n in renamed.values() if list(renamed.values()).count(n) > 1})
    if dup:
        raise RecordingError(f"{p}: --rename gives two channels the name(s) {dup}")
    if channels is None:
        out = []
        for name, entries in index.items():
            for g, i in entries:
                if (g, i) in renamed:
                    out.append((renamed[(g, i)], name, g, i))
                elif name not in picked_names and name not in rename:
                    out.append((name, name, g, i))
        seen: dict[str, list[tuple[int, int]]] = {}
        for new, _, g, i in out:
            seen.setdefault(new, []).append((g, i))
        for new, entries in seen.items():
            if len(entries) > 1:
                raise RecordingError(f"{p}: channel {new!r} is in {_groups_text(mdf, entries)}; "
                                     f"pick one with --rename {new}@{entries[0][0]}:{new} "
                                     "(NAME@GROUP, groups from 0)")
        return out
    by_new = {new: (g, i) for (g, i), new in renamed.items()}
    out, missing = [], []
    for want in channels:
        if want in by_new:
            g, i = by_new[want]
            out.append((want, mdf.groups[g].channels[i].name, g, i))
        elif want in index and want not in picked_names and want not in rename:
            name, g, i = _pick(p, mdf, index, want, "channel")
            out.append((want, name, g, i))
        else:
            missing.append(want)
    if missing:
        raise RecordingError(f"{p}: no channel(s) {missing}; channels: {_listing(list(index))} "
                             "(--rename OLD:NEW maps a recording's names, NAME@GROUP picks a "
                             "group)")
    return out


@dataclass(frozen=True, slots=True)
class _Series:
    """One selected channel after its checks: samples at its own times."""

    name: str          # as in the dataset (after --rename)
    group: int
    t: np.ndarray      # (n,) strictly increasing [s]
    x: np.ndarray      # (n,) float64, no NaN unless drop_nan
    step: float        # mean step over whole sample times [s], 12 significant digits
    interpolated: int  # NaN samples interpolated
    filled: int        # missing samples put back


def _fmt_t(t: float) -> str:
    return f"{t:.10g} s"


def _channel(p: Path, where: str, name: str, ts: np.ndarray, x: np.ndarray, *,
             drop_nan: bool, interpolate_gaps: bool) -> tuple[np.ndarray, np.ndarray, float,
                                                              int, int]:
    """One channel checked: time stamps, values, step, samples interpolated and filled."""
    what = f"{p}: {where}: channel {name!r}"
    if ts.size < 2:
        raise RecordingError(f"{what}: {ts.size} sample(s); no sample time")
    if not np.isfinite(ts).all():
        k = int(np.flatnonzero(~np.isfinite(ts))[0])
        raise RecordingError(f"{what}: time stamp {ts[k]} at sample {k} (from 0)")
    steps = np.diff(ts)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        how = "repeats" if steps[k - 1] == 0 else "goes backwards"
        raise RecordingError(f"{what}: time {how} at sample {k} (from 0): {_fmt_t(ts[k - 1])} "
                             f"then {_fmt_t(ts[k])}; the group's time must increase")
    if np.isinf(x).any():
        k = int(np.flatnonzero(np.isinf(x))[0])
        raise RecordingError(f"{what}: infinite at time {_fmt_t(ts[k])}")
    nan = np.isnan(x)
    interpolated = 0
    if nan.any():
        if interpolate_gaps:
            ok = np.flatnonzero(~nan)
            if ok.size < 2:
                raise RecordingError(f"{what}: fewer than two samples that are not NaN")
            keep = slice(int(ok[0]), int(ok[-1]) + 1)  # leading and trailing NaN runs dropped
            ts, x, nan = ts[keep], x[keep].copy(), nan[keep]
            interpolated = int(nan.sum())
            x[nan] = np.interp(ts[nan], ts[~nan], x[~nan])
            steps = np.diff(ts)
        elif not drop_nan:
            k = int(np.flatnonzero(nan)[0])
            raise RecordingError(f"{what}: NaN (or invalid) at time {_fmt_t(ts[k])} "
                                 f"({int(nan.sum())} such sample(s)); pass --interpolate-gaps "
                                 "to interpolate over them, or --drop-nan to drop those rows")
    median = float(np.median(steps))
    gaps = np.flatnonzero(steps > GAP_FACTOR * median)
    # the mean step over whole sample times, to 12 digits: time stamps written as 0.01 * k
    # give 0.01, where the median of their differences is 0.01 - 1e-14
    whole = np.maximum(np.rint(steps / median), 1.0)
    dt = float(f"{(ts[-1] - ts[0]) / whole.sum():.12g}")
    filled = 0
    if gaps.size:
        k = int(gaps[0])
        missing = np.rint(steps[gaps] / dt).astype(int) - 1
        if not interpolate_gaps:
            raise RecordingError(f"{what}: no samples from {_fmt_t(ts[k])} to {_fmt_t(ts[k + 1])}"
                                 f" (about {int(missing[0])} missing at its step {dt:.7g} s; "
                                 f"{gaps.size} such gap(s)); pass --interpolate-gaps to fill "
                                 "them by linear interpolation")
        extra = [ts[a] + (ts[a + 1] - ts[a]) * np.arange(1, m + 1) / (m + 1)
                 for a, m in zip(gaps, np.maximum(missing, 1))]
        new_t = np.concatenate(extra)
        filled = int(new_t.size)
        all_t = np.concatenate([ts, new_t])
        order = np.argsort(all_t, kind="stable")
        all_x = np.concatenate([x, np.interp(new_t, ts, x)])
        ts, x = all_t[order], all_x[order]
    return ts, x, dt, interpolated, filled


def resample(ts: np.ndarray, x: np.ndarray, grid: np.ndarray, method: str) -> np.ndarray:
    """Values of the samples ``(ts, x)`` at the times ``grid``.

    Parameters
    ----------
    ts : (n,) ndarray
        Strictly increasing sample times [s].
    x : (n,) ndarray
    grid : (m,) ndarray
        Times within ``[ts[0], ts[-1]]`` (up to the snap tolerance).
    method : {'hold', 'linear'}
        ``hold``: ``x[j]`` with ``j`` the last sample at or before the grid time; ``linear``:
        ``numpy.interp``.  Either way a grid time within ``1e-9`` grid steps of a sample time
        takes that sample's value exactly.

    Returns
    -------
    (m,) ndarray
    """
    step = float(grid[1] - grid[0]) if grid.size > 1 else 1.0
    j = np.clip(np.searchsorted(ts, grid + _SNAP * step, side="right") - 1, 0, ts.size - 1)
    if method == "hold":
        return x[j]
    out = np.interp(grid, ts, x)
    exact = np.abs(ts[j] - grid) <= _SNAP * step
    out[exact] = x[j[exact]]
    return out


def read_plain_mdf(p: Path, *, channels: Sequence[str] | None = None,
                   sample_time: float | None = None, resample_method: str | None = None,
                   rename: Mapping[str, str] | None = None, drop_nan: bool = False,
                   interpolate_gaps: bool = False) -> Dataset:
    """An MDF recording from elsewhere, resampled to one grid (see the module docstring).

    Parameters
    ----------
    p : Path
    channels : sequence of str, optional
        The channels wanted, by their names after ``rename``; default every numeric 1-D
        channel (master channels and text, byte-array and structure channels left out).
    sample_time : float, optional
        The grid step [s]; default the slowest selected channel's step.
    resample_method : {'hold', 'linear'}, optional
        Default ``hold``.
    rename : mapping of str to str, optional
        ``OLD`` (``NAME`` or ``NAME@GROUP``) -> ``NEW``.
    drop_nan, interpolate_gaps : bool
        See the module docstring.

    Returns
    -------
    Dataset
        ``time`` (the grid) and the selected channels, in the order asked for (default: file
        order).

    Raises
    ------
    RecordingError
        One line naming the file and, where it applies, the group, channel and time.
    """
    rename = dict(rename or {})
    method = DEFAULT_RESAMPLE if resample_method is None else resample_method
    if method not in RESAMPLE_METHODS:
        raise RecordingError(f"--resample: expected one of {', '.join(RESAMPLE_METHODS)}; got "
                             f"{method!r}")
    if sample_time is not None and not (math.isfinite(sample_time) and sample_time > 0):
        raise RecordingError(f"--sample-time: expected a positive number; got {sample_time}")
    with _opened(p) as mdf:
        index = _index(mdf)
        if not index:
            raise RecordingError(f"{p}: no channels besides the master (time) channels")
        selected = _selection(p, mdf, index, channels, rename)
        clash = [new for new, *_ in selected if new == "time"]
        if clash:
            raise RecordingError(f"{p}: a channel 'time' besides the groups' master channels; "
                                 "rename it with --rename time@GROUP:NEW")
        sigs = mdf.select([(name, g, i) for _, name, g, i in selected]) if selected else []
        version = str(mdf.version)
        labels = {g: _group_label(mdf, g) for _, _, g, _ in selected}
        units, series = {}, []
        explicit = channels is not None
        for (new, name, g, i), sig in zip(selected, sigs):
            samples = np.asarray(sig.samples)
            if samples.ndim != 1 or samples.dtype.kind not in "biuf":
                if explicit:
                    raise RecordingError(f"{p}: {labels[g]}: channel {name!r} is not numeric "
                                         f"1-D (dtype {samples.dtype}, shape {samples.shape})")
                continue
            x = samples.astype(np.float64)
            inval = getattr(sig, "invalidation_bits", None)
            if inval is not None:
                x[np.asarray(inval, dtype=bool)] = np.nan
            ts = np.asarray(sig.timestamps, dtype=np.float64)
            series.append((new, name, g, ts, x))
            units[new] = str(sig.unit or "")
    if not series:
        raise RecordingError(f"{p}: no numeric 1-D channels")
    checked = [_Series(name, g, *_channel(p, labels[g], source, ts, x, drop_nan=drop_nan,
                                          interpolate_gaps=interpolate_gaps))
               for name, source, g, ts, x in series]
    dt = sample_time if sample_time is not None else max(c.step for c in checked)
    t0 = max(float(c.t[0]) for c in checked)
    t1 = min(float(c.t[-1]) for c in checked)
    if t1 < t0:
        spans = ", ".join(f"{c.name!r} {c.t[0]:.10g} to {c.t[-1]:.10g} s" for c in checked)
        raise RecordingError(f"{p}: the selected channels have no time in common: {spans}")
    n = int(math.floor((t1 - t0) / dt + _SNAP)) + 1
    grid = t0 + np.arange(n) * dt
    data = np.column_stack([grid] + [resample(c.t, c.x, grid, method) for c in checked])
    names = ["time"] + [c.name for c in checked]
    dropped = 0
    if drop_nan:
        keep = ~np.isnan(data).any(axis=1)
        dropped = int((~keep).sum())
        data = data[keep]
        if data.shape[0] == 0:
            raise RecordingError(f"{p}: every grid row has a NaN (--drop-nan)")
    meta = {"source": str(p), "format": "mdf", "mdf_version": version, "sample_time": dt,
            "resample": method, "start_time": t0, "units": {"time": "s", **units},
            "groups": {c.name: c.group for c in checked}, "rename": rename,
            "time_column": None, "dropped_rows": dropped,
            "interpolated_samples": {c.name: c.interpolated for c in checked if c.interpolated},
            "filled_samples": {c.name: c.filled for c in checked if c.filled}}
    return Dataset(channels=tuple(names), data=data, metadata=meta)

