"""The co-simulation master: engine and ECU FMUs coupled every communication step.

One master step ``t_k -> t_k + h`` (fmus/INTERFACE.md):

1. engine inputs ``TPS[k], rpm_setpoint[k], VIgnition[k]`` and the ECU's previous ``fpw, SA``;
2. engine ``doStep``; read its outputs at ``t_{k+1}``;
3. ECU inputs from those outputs plus ``SA_offset[k+1], fuel_multiplier[k+1], VIgnition[k+1]``;
   ECU ``doStep``; read ``fpw, SA, stft, ltft, trim_total``;
4. sample ``k + 1`` is the engine outputs and the ECU outputs just computed.

Speed: every sample is one row of a preallocated float64 buffer laid out so that each FMI call
reads or writes a contiguous run of that row in place (the engine writes its outputs straight
into the slots the ECU reads, the ECU writes ``fpw, SA`` straight into the next engine-input slots).
The inner loop is six direct C calls on integer addresses plus a status comparison each, nothing
else.
"""

from __future__ import annotations

import ctypes
import os
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from . import __version__
from .dataset import Dataset
from .errors import BenchError
from .excitation import make_excitation
from .faults import apply_recorded, engine_fault_parameters
from .fmi import FMI2_WARNING, Slave, sha256
from .scenario import Scenario
from .seeds import derive_seeds

__all__ = ["CHANNELS", "PAPER_CHANNELS", "TRUTH_CHANNELS", "Bench", "simulate", "channel_units"]

#: The paper's channels, in its order.
PAPER_CHANNELS: tuple[str, ...] = ("time", "afr", "torque", "TPS", "VIgnition", "fpw", "maf", "map",
                                   "rpm", "SA", "Tcool", "Texh")
#: Ground truth recorded alongside.
TRUTH_CHANNELS: tuple[str, ...] = ("afr_true", "stft", "ltft", "injector_gain", "afr_sensor_bias")
CHANNELS: tuple[str, ...] = PAPER_CHANNELS + TRUTH_CHANNELS

# Row layout.  Segment A: engine inputs; the ECU writes fpw..trim_total (+ extra ECU outputs)
# into A[3:].  Segment B: ECU inputs; the engine writes its outputs (+ extras) into B[3:].
_ENGINE_IN = ("TPS", "rpm_setpoint", "VIgnition", "fpw", "SA")
_ECU_OUT = ("fpw", "SA", "stft", "ltft", "trim_total")
_ECU_EXC = ("VIgnition", "SA_offset", "fuel_multiplier")
_ENGINE_OUT = ("maf", "rpm", "map", "afr", "Tcool", "torque", "Texh", "afr_true",
               "injector_gain_active", "afr_sensor_bias_active")
_ECU_IN = _ECU_EXC + _ENGINE_OUT[:5]

# Dataset channel -> buffer column name (prefixed by its segment).
_SOURCE = {"afr": "B:afr", "torque": "B:torque", "TPS": "A:TPS", "VIgnition": "A:VIgnition",
           "fpw": "A:fpw", "maf": "B:maf", "map": "B:map", "rpm": "B:rpm", "SA": "A:SA",
           "Tcool": "B:Tcool", "Texh": "B:Texh", "afr_true": "B:afr_true", "stft": "A:stft",
           "ltft": "A:ltft", "injector_gain": "B:injector_gain_active",
           "afr_sensor_bias": "B:afr_sensor_bias_active"}


@dataclass(frozen=True, slots=True)
class _Layout:
    """Columns of one buffer row: ``A = engine inputs | ECU outputs``, ``B = ECU inputs |
    engine outputs``; offsets in bytes from the row start."""

    ecu_out: tuple[str, ...]
    engine_out: tuple[str, ...]

    @property
    def a(self) -> tuple[str, ...]:
        return _ENGINE_IN[:3] + self.ecu_out

    @property
    def b(self) -> tuple[str, ...]:
        return _ECU_EXC + self.engine_out

    @property
    def width(self) -> int:
        return len(self.a) + len(self.b)

    @property
    def off_ecu_out(self) -> int:
        return 8 * 3

    @property
    def off_ecu_in(self) -> int:
        return 8 * len(self.a)

    @property
    def off_engine_out(self) -> int:
        return 8 * (len(self.a) + len(_ECU_EXC))

    def columns(self) -> dict[str, int]:
        col = {f"A:{name}": i for i, name in enumerate(self.a)}
        col.update({f"B:{name}": len(self.a) + i for i, name in enumerate(self.b)})
        return col


class Bench:
    """Engine + ECU co-simulation; instances are created once and reused across runs.

    Parameters
    ----------
    engine_fmu, ecu_fmu : str or Path
        The two ``.fmu`` files (``fmus.ensure_fmu('engine')``, ``fmus.ensure_fmu('ecu')``).
    engine_map : mapping of str to str, optional
        ``{interface name: the engine FMU's variable name}`` for an engine FMU of one's own whose
        names differ from fmus/INTERFACE.md (a scenario's ``plant: {fmu: PATH, map: {...}}``;
        :func:`bench.validate.check_engine_fmu` checks it first).  Names not in it are the
        interface's.

    Examples
    --------
    >>> with Bench(engine_fmu, ecu_fmu) as bench:          # doctest: +SKIP
    ...     nominal = bench.run(scenario)
    ...     faulty = bench.run(other_scenario)
    """

    def __init__(self, engine_fmu: str | Path, ecu_fmu: str | Path, *,
                 engine_map: dict[str, str] | None = None) -> None:
        self._paths = (Path(engine_fmu), Path(ecu_fmu))
        self._map = dict(engine_map or {})
        self._engine: Slave | None = None
        self._ecu: Slave | None = None
        self._sha: dict[str, str] = {}

    def __enter__(self) -> Bench:
        engine = Slave(self._paths[0], "engine")
        ecu = Slave(self._paths[1], "ecu")
        engine.open()
        try:
            ecu.open()
        except BaseException:
            engine.close()
            raise
        self._engine, self._ecu = engine, ecu
        self._sha = {"engine": sha256(self._paths[0]), "ecu": sha256(self._paths[1])}
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        engine, ecu = self._engine, self._ecu
        self._engine = self._ecu = None
        try:
            if ecu is not None:
                ecu.__exit__(exc_type, exc, tb)
        finally:
            if engine is not None:
                engine.__exit__(exc_type, exc, tb)

    def run(self, scenario: Scenario, *, progress: bool = False,
            extra_channels: tuple[str, ...] = (), command: str | None = None,
            noise_seed: int | None = None, monitor: Any = None) -> Dataset:
        """Simulate ``scenario`` and return its dataset.

        Parameters
        ----------
        scenario : Scenario
        progress : bool
            Show progress on stderr: a tqdm bar on a terminal, otherwise (a log, CI) a plain
            line every 10 s, none for a shorter run (see :class:`_PlainProgress`).
        extra_channels : tuple of str
            More engine/ECU outputs to record after :data:`CHANNELS` (e.g. ``fpw_eff``,
            ``trim_total``, ``map_true``).
        command : str, optional
            Creation command for the metadata (default: ``sys.argv``).
        noise_seed : int, optional
            The engine FMU's sensor-noise ``seed`` instead of the one derived from the scenario
            seed; the excitation (every other stream) stays the scenario's.  The Monte Carlo of
            ``enginebench validate`` varies only this (:func:`bench.validate.replication_noise_seed`).
        monitor : bench.monitor_tap.MonitorTap, optional
            An open monitor FMU stepped every sample inside the master loop on the sample just
            made (after the loop, on the recorded rows, when a ``recorded`` fault is injected);
            its outputs (``W_U``, ``W_U[<fault>]``, ``alarm``, ``valid``) become channels.

        Returns
        -------
        Dataset
            Channels :data:`CHANNELS` + ``extra_channels`` (+ the monitor's outputs), shape
            ``(scenario.samples, n)``.

        Raises
        ------
        FmiStatusError
            Any FMI call failing; names the call, the time and the status.
        """
        if self._engine is None or self._ecu is None:
            raise RuntimeError("Bench.run needs an open bench: use 'with Bench(...) as bench'")
        engine, ecu = self._engine, self._ecu
        clash = [c for c in extra_channels if c in CHANNELS or extra_channels.count(c) > 1]
        if clash:
            raise BenchError(f"extra channels {clash} repeat a recorded channel")
        known = set(_ENGINE_IN) | set(_ECU_OUT) | set(_ECU_EXC) | set(_ENGINE_OUT)
        extra = tuple(c for c in extra_channels if c not in known)
        for c in extra:
            where = [s for s in (engine, ecu)
                     if c in s.variables and s.variables[c].causality == "output"
                     and s.variables[c].type == "Real"]
            if not where:
                raise BenchError(f"extra channel {c!r} is not a Real output of the engine or ECU")
        extra_engine = tuple(c for c in extra if engine.variables.get(c) is not None
                             and engine.variables[c].causality == "output")
        extra_ecu = tuple(c for c in extra if c not in extra_engine)
        lay = _Layout(_ECU_OUT + extra_ecu, _ENGINE_OUT + extra_engine)
        seeds = derive_seeds(scenario.seed)
        if noise_seed is None:
            noise_seed = seeds.noise_seed
        elif isinstance(noise_seed, bool) or not 0 <= int(noise_seed) < 2 ** 31:
            raise BenchError(f"noise_seed must be a non-negative int32; got {noise_seed!r}")
        exc = make_excitation(scenario.profile, samples=scenario.samples,
                              sample_time=scenario.sample_time, seeds=seeds)
        in_loop = scenario.faults if scenario.injection == "in_loop" else ()

        n, h = scenario.samples, scenario.sample_time
        buf = np.zeros((n, lay.width))
        col = lay.columns()
        for name in ("TPS", "rpm_setpoint", "VIgnition"):
            buf[:, col[f"A:{name}"]] = exc.column(name)
        for name in _ECU_EXC:
            buf[:, col[f"B:{name}"]] = exc.column(name)

        stop = (n - 1) * h
        engine_params = {**scenario.engine.parameters(), **engine_fault_parameters(in_loop),
                         "seed": int(noise_seed), "noise_enable": scenario.noise,
                         "rpm_start": float(buf[0, col["A:rpm_setpoint"]]),
                         # the FMU initialises its manifold at steady state for these inputs
                         **{name: float(buf[0, col[f"A:{name}"]])
                            for name in ("TPS", "rpm_setpoint", "VIgnition")}}
        ecu_params: dict[str, Any] = dict(scenario.ecu.parameters())
        if "task_period" in ecu.variables:
            ecu_params["task_period"] = h
        row = buf.strides[0]
        base = buf.ctypes.data
        if self._map:  # an engine FMU of one's own with other names
            engine_params = {self._map.get(k, k): v for k, v in engine_params.items()}
        e_name = self._map.get
        e_in = engine.vr_array(tuple(e_name(c, c) for c in _ENGINE_IN))
        e_out = engine.vr_array(tuple(e_name(c, c) for c in lay.engine_out))
        c_in, c_out = ecu.vr_array(_ECU_IN), ecu.vr_array(lay.ecu_out)
        afr_col = col["B:afr"]

        def init_engine(fuel: dict[str, float]) -> Any:
            engine.setup(0.0, stop)
            engine.set_values({**engine_params, **fuel}, 0.0)
            engine.enter_initialization(0.0)
            engine.exit_initialization(0.0)
            e = engine.raw()
            engine.check(e.get_real(e.component, _addr(e_out), len(e_out),
                                    base + lay.off_engine_out), "fmi2GetReal", 0.0)
            return e

        def init_ecu() -> Any:
            ecu.setup(0.0, stop)
            ecu.set_values(ecu_params, 0.0)
            ecu.enter_initialization(0.0)
            c = ecu.raw()
            ecu.check(c.set_real(c.component, _addr(c_in), len(c_in), base + lay.off_ecu_in),
                      "fmi2SetReal", 0.0)
            ecu.exit_initialization(0.0)
            ecu.check(c.get_real(c.component, _addr(c_out), len(c_out), base + lay.off_ecu_out),
                      "fmi2GetReal", 0.0)
            return c

        # Consistent start at t = 0 in two passes: the engine's initial state (manifold, film,
        # exhaust afr) depends on the first fpw, which the ECU computes from the engine's outputs.
        # Pass 1: engine with its start fpw -> ECU feed-forward with afr at target -> fpw0, SA0.
        # Pass 2: reset; engine initialised with fpw0, SA0 -> ECU with the real outputs.
        init_engine({})
        measured = buf[0, afr_col]
        buf[0, afr_col] = (scenario.ecu.afr_target if scenario.ecu.afr_target is not None
                           else ecu.start("afr_target"))
        init_ecu()
        buf[0, afr_col] = measured
        e = init_engine({"fpw": float(buf[0, col["A:fpw"]]), "SA": float(buf[0, col["A:SA"]])})
        c = init_ecu()

        names = CHANNELS + tuple(extra_channels)
        sources = {name: col[_SOURCE.get(name) or (f"A:{name}" if f"A:{name}" in col
                                                   else f"B:{name}")] for name in names[1:]}
        recorded = scenario.injection == "recorded" and bool(scenario.faults)
        tap_step = None
        if monitor is not None and not recorded:  # in the loop, on the buffer's rows
            tap_step = monitor.start(sources, base, row, n, h)
        _loop(e, c, engine.check, ecu.check, (e_in, e_out), (c_in, c_out), lay, base, row, n,
              h, progress, tap_step)
        engine.terminate(stop)
        ecu.terminate(stop)

        data = np.empty((n, len(names)))
        data[:, 0] = np.arange(n) * h
        for j, name in enumerate(names[1:], start=1):
            data[:, j] = buf[:, sources[name]]
        if recorded:
            data = apply_recorded(scenario.faults, names, data)
        if monitor is not None:
            if recorded:  # the fault is in the recording: the monitor reads the recorded rows
                taps = monitor.run_over(data, {c: j for j, c in enumerate(names)}, h)
            else:
                taps = monitor.finish()
            names = names + monitor.channels
            data = np.column_stack([data, taps])
        meta = {"scenario_name": scenario.name, "scenario_text": scenario.text,
                "scenario_source": scenario.source, "seed": scenario.seed,
                "noise_seed": int(noise_seed), "sample_time": h, "samples": n,
                "injection": scenario.injection, "fmu_sha256": dict(self._sha),
                "engine_parameters": {k: v for k, v in engine_params.items()
                                      if k not in ("TPS", "rpm_setpoint", "VIgnition")},
                "ecu_parameters": ecu_params,
                "package_version": __version__,
                "command": command if command is not None else shlex.join(sys.argv)}
        if monitor is not None:
            meta["monitor_fmu"] = {**monitor.metadata(),
                                   "stepped": "after the loop, on the recorded rows" if recorded
                                   else "in the master loop"}
        return Dataset(channels=names, data=data, metadata=meta)



def _addr(arr: Any) -> int:
    return ctypes.addressof(arr)


def _bar_size(stream: Any) -> dict[str, int]:
    """tqdm size arguments for ``stream``: none when the terminal reports its size, 80 x 24 when
    it reports 0 x 0 (a bare pty: ``script -c``, ``docker exec -t``), where tqdm draws nothing."""
    try:
        size = os.get_terminal_size(stream.fileno())
    except (AttributeError, OSError, ValueError):
        return {}
    return {} if size.columns and size.lines else {"ncols": 80, "nrows": 24}


#: Seconds between the plain progress lines written when stderr is not a terminal.
_PLAIN_PROGRESS_EVERY = 10.0


class _PlainProgress:
    """Progress for a log (stderr not a terminal), where a tqdm bar draws nothing.

    ``update(steps)`` like tqdm's; every :data:`_PLAIN_PROGRESS_EVERY` seconds one line
    ``simulate: 42 % (49,237 / 117,230 samples, 10.0 s)``, and a last ``100 %`` line when the run
    finishes after having printed any.  A run shorter than the interval prints nothing: a short
    simulation needs no progress report, and scripts that read stderr see no chatter.
    """

    def __init__(self, n_samples: int, stream: Any) -> None:
        self._n, self._stream = n_samples, stream
        self._done = 1  # sample 0 is the initial state
        self._start = time.monotonic()
        self._next = self._start + _PLAIN_PROGRESS_EVERY
        self._printed = False

    def update(self, steps: int) -> None:
        self._done += steps
        now = time.monotonic()
        if now >= self._next or (self._printed and self._done >= self._n):
            self._next = now + _PLAIN_PROGRESS_EVERY
            self._printed = True
            pct = 100 * self._done // self._n
            print(f"simulate: {pct} % ({self._done:,} / {self._n:,} samples, "
                  f"{now - self._start:.1f} s)", file=self._stream, flush=True)

    def close(self) -> None:
        pass


def _loop(e: Any, c: Any, echeck: Any, ccheck: Any, eng_vrs: tuple[Any, Any],
          ecu_vrs: tuple[Any, Any], lay: _Layout, base: int, row: int, n: int, h: float,
          progress: bool, tap: Callable[[int], None] | None = None) -> None:
    """Steps 0 .. n-2 of the master (module docstring), in chunks for the progress report.

    ``tap(k)`` (a :class:`bench.monitor_tap.MonitorTap` step) runs on each sample ``k`` once it
    is complete: at the start of step ``k`` for ``k < n - 1``, after the loop for the last."""
    e_set, e_step, e_get, ec = e.set_real, e.do_step, e.get_real, e.component
    c_set, c_step, c_get, cc = c.set_real, c.do_step, c.get_real, c.component
    e_in, e_out = (_addr(a) for a in eng_vrs)
    c_in, c_out = (_addr(a) for a in ecu_vrs)
    ne_in, ne_out = len(eng_vrs[0]), len(eng_vrs[1])
    nc_in, nc_out = len(ecu_vrs[0]), len(ecu_vrs[1])
    off_e_out, off_c_in, off_c_out = lay.off_engine_out, lay.off_ecu_in, lay.off_ecu_out
    steps = n - 1
    bar: Any = None
    if progress and not sys.stderr.isatty():
        bar = _PlainProgress(n, sys.stderr)
    elif progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, unit="step", unit_scale=True, file=sys.stderr,
                   **_bar_size(sys.stderr))
    chunk = 2000 if bar is not None else max(steps, 1)
    warn = FMI2_WARNING
    try:
        for start in range(0, steps, chunk):
            a = base + start * row
            for k in range(start, min(start + chunk, steps)):
                # a: this row (inputs of step k); a + row: the next sample.  Statuses above
                # fmi2Warning go to Slave.check, which raises FmiStatusError.
                t = k * h
                nxt = a + row
                if tap is not None:
                    tap(k)
                s = e_set(ec, e_in, ne_in, a)
                if s > warn:
                    echeck(s, "fmi2SetReal", t)
                s = e_step(ec, t, h, 1)
                if s > warn:
                    echeck(s, "fmi2DoStep", t)
                s = e_get(ec, e_out, ne_out, nxt + off_e_out)
                if s > warn:
                    echeck(s, "fmi2GetReal", t + h)
                s = c_set(cc, c_in, nc_in, nxt + off_c_in)
                if s > warn:
                    ccheck(s, "fmi2SetReal", t + h)
                s = c_step(cc, t, h, 1)
                if s > warn:
                    ccheck(s, "fmi2DoStep", t)
                s = c_get(cc, c_out, nc_out, nxt + off_c_out)
                if s > warn:
                    ccheck(s, "fmi2GetReal", t + h)
                a = nxt
            if bar is not None:
                bar.update(min(chunk, steps - start))
        if tap is not None:
            tap(n - 1)
    finally:
        if bar is not None:
            bar.close()


def simulate(scenario: Scenario, *, engine_fmu: str | Path, ecu_fmu: str | Path,
             progress: bool = False, extra_channels: tuple[str, ...] = (),
             command: str | None = None, monitor: Any = None) -> Dataset:
    """Open a :class:`Bench`, run ``scenario`` once and close (see :meth:`Bench.run`;
    ``monitor``: an open :class:`bench.monitor_tap.MonitorTap` stepped in the loop)."""
    with Bench(engine_fmu, ecu_fmu) as bench:
        return bench.run(scenario, progress=progress, extra_channels=extra_channels,
                         command=command, monitor=monitor)


def channel_units(engine_fmu: str | Path, ecu_fmu: str | Path,
                  channels: tuple[str, ...] = CHANNELS) -> dict[str, str]:
    """The unit of each dataset channel, from the FMUs' ``modelDescription.xml``.

    A channel takes the ``unit`` of the FMU variable it is recorded from (``injector_gain``
    from ``injector_gain_active``, ...; the ECU's for ``fpw``, ``SA``, ``stft``, ``ltft``);
    ``time`` is in s.  A channel without a Real variable of that name gets ``""``.

    Returns
    -------
    dict of str to str
        ``{channel: unit}`` for every name in ``channels``.
    """
    import xml.etree.ElementTree as ET
    import zipfile

    units: dict[str, dict[str, str]] = {}
    for seg, fmu in (("A", ecu_fmu), ("B", engine_fmu)):
        with zipfile.ZipFile(fmu) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        units[seg] = {v.get("name", ""): real.get("unit", "")
                      for v in root.iter("ScalarVariable")
                      if (real := v.find("Real")) is not None}
    out = {}
    for name in channels:
        if name == "time":
            out[name] = "s"
            continue
        seg, _, var = _SOURCE.get(name, f"B:{name}").partition(":")
        out[name] = units[seg].get(var) or units["B" if seg == "A" else "A"].get(var, "")
    return out
