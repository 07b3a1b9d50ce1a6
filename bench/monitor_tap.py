"""A monitor FMU stepped inside the co-simulation, beside the engine and the ECU (issue #10).

``enginebench export MODEL.json --monitor --fault ... -o monitor.fmu`` writes the streaming
score monitor as an FMI 2.0 co-simulation FMU (:func:`bench.export.build_monitor_fmu`): its
Real inputs are the model's measured channels (outputs, then input channels), its outputs
``W_U``, ``W_U[<fault>]`` (Real) and ``alarm``, ``valid`` (Boolean).  A :class:`MonitorTap`
opens such an FMU (or any FMI 2.0 CS FMU whose Real inputs are recorded channels) and steps it
once per sample of the master loop of :class:`bench.cosim.Bench`: sample ``k`` of the row
buffer -- the engine's outputs at ``t_k`` and the ECU's ``fpw, SA`` computed from them -- is
set, ``fmi2DoStep(t_k, h)``, and its outputs are read into row ``k`` of the tap's own buffers,
which become dataset channels after the engine's.  This is a monitor in the loop of a SIL bench:
it sees what the ECU sees, sample by sample, and nothing from the future.

With ``injection: recorded`` a scenario's faults are applied to the recording after the
co-simulation (between the sensor and the logger, :func:`bench.faults.apply_recorded`); the tap
then steps over the recorded rows after the loop, so that it sees what a logger-side monitor
sees.  Either way its ``W_U`` is the batch monitor's on the dataset (``monitoring.monitor``).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from .errors import BenchError
from .fmi import FMI2_WARNING, Slave, sha256

__all__ = ["MonitorTap"]

_DOUBLE = 8  # bytes per float64 slot of a row


class MonitorTap:
    """An FMU stepped on the recorded channels of every sample (see the module docstring).

    Parameters
    ----------
    fmu : str or Path
        An FMI 2.0 co-simulation FMU whose Real inputs are channels the bench records
        (``bench.cosim.CHANNELS`` or the run's extra channels); the monitor FMU of
        ``enginebench export --monitor``.
    parameters : mapping of str to float, int or bool, optional
        Values for its parameters (``threshold``, ``burn_in``), set before initialisation.

    Notes
    -----
    Its Real and Boolean outputs are recorded as channels of the same names, so none may be a
    recorded channel's name.  Open it (``with MonitorTap(...) as tap``) and pass it to
    :meth:`bench.cosim.Bench.run` (``monitor=tap``); one instance serves many runs.
    """

    def __init__(self, fmu: str | Path,
                 parameters: Mapping[str, float | int | bool] | None = None) -> None:
        self.fmu = Path(fmu)
        self.parameters = dict(parameters or {})
        self._slave: Slave | None = None
        self.inputs: tuple[str, ...] = ()
        self.real_outputs: tuple[str, ...] = ()
        self.boolean_outputs: tuple[str, ...] = ()
        self.sha256 = ""
        # a run's output buffers, the ctypes arrays its calls use, its length and step
        self._real = np.zeros((0, 0))
        self._bool = np.zeros((0, 0), dtype=np.int32)
        self._keep: Any = None
        self._n, self._h = 0, 0.0

    # ---------------------------------------------------------------- lifecycle
    def __enter__(self) -> MonitorTap:
        slave = Slave(self.fmu, "monitor")
        slave.open()
        try:
            vs = slave.variables.values()
            self.inputs = tuple(v.name for v in vs if v.causality == "input")
            bad = [v.name for v in vs if v.causality == "input" and v.type != "Real"]
            if bad:
                raise BenchError(f"{self.fmu}: inputs {bad} are not Real; a monitor FMU's "
                                 "inputs are recorded channels")
            self.real_outputs = tuple(v.name for v in vs
                                      if v.causality == "output" and v.type == "Real")
            self.boolean_outputs = tuple(v.name for v in vs
                                         if v.causality == "output" and v.type == "Boolean")
            if not self.real_outputs and not self.boolean_outputs:
                raise BenchError(f"{self.fmu}: no Real or Boolean outputs to record")
            unknown = [k for k in self.parameters
                       if k not in slave.variables or slave.variables[k].causality != "parameter"]
            if unknown:
                have = sorted(v.name for v in vs if v.causality == "parameter")
                raise BenchError(f"{self.fmu}: no parameter(s) {unknown}; it has "
                                 f"{', '.join(have) or 'none'}")
        except BaseException:
            slave.close()
            raise
        self._slave, self.sha256 = slave, sha256(self.fmu)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        slave, self._slave = self._slave, None
        if slave is not None:
            slave.close()

    @property
    def channels(self) -> tuple[str, ...]:
        """The channels it adds to a dataset: its Real outputs, then its Boolean ones."""
        return self.real_outputs + self.boolean_outputs

    def metadata(self) -> dict[str, Any]:
        """What a dataset records of it: the file's name and SHA-256, the parameters set."""
        return {"fmu": self.fmu.name, "sha256": self.sha256, "parameters": dict(self.parameters)}

    # ---------------------------------------------------------------- a run
    def start(self, columns: Mapping[str, int], base: int, row: int, n: int,
              h: float) -> Callable[[int], None]:
        """Initialise for a run of ``n`` samples and return ``step(k)``.

        Parameters
        ----------
        columns : mapping of str to int
            Channel name -> column of the row buffer holding it.
        base, row : int
            The row buffer's address and row stride [bytes] (float64 slots).
        n : int
            Samples of the run.
        h : float
            Communication step [s].

        Returns
        -------
        callable
            ``step(k)``: set sample ``k``'s inputs from row ``k``, ``fmi2DoStep(k h, h)``, read
            the outputs into row ``k`` of :meth:`finish`'s arrays.

        Raises
        ------
        BenchError
            An input that is not a recorded channel (naming the FMU and the channels).
        """
        if self._slave is None:
            raise RuntimeError("MonitorTap.start needs an open tap: 'with MonitorTap(...)'")
        slave = self._slave
        missing = [c for c in self.inputs if c not in columns]
        if missing:
            raise BenchError(f"{self.fmu}: inputs {missing} are not recorded channels; it can "
                             f"read {', '.join(sorted(columns))}")
        clash = [c for c in self.channels if c in columns]
        if clash:
            raise BenchError(f"{self.fmu}: outputs {clash} have the names of recorded channels")
        # contiguous runs of buffer columns: one fmi2SetReal each
        order = sorted(self.inputs, key=lambda c: columns[c])
        runs: list[tuple[Any, int, int]] = []
        group: list[str] = []
        for name in order:
            if group and columns[name] != columns[group[-1]] + 1:
                runs.append((slave.vr_array(tuple(group)), len(group), columns[group[0]]))
                group = []
            group.append(name)
        if group:
            runs.append((slave.vr_array(tuple(group)), len(group), columns[group[0]]))
        self._real = np.zeros((n, len(self.real_outputs)))
        self._bool = np.zeros((n, max(len(self.boolean_outputs), 1)), dtype=np.int32)
        r_vr, b_vr = slave.vr_array(self.real_outputs), slave.vr_array(self.boolean_outputs)
        self._keep = (runs, r_vr, b_vr)  # the ctypes arrays live while the run does

        slave.setup(0.0, n * h)
        if self.parameters:
            slave.set_values(self.parameters, 0.0)
        slave.enter_initialization(0.0)
        slave.exit_initialization(0.0)
        raw = slave.raw()
        c, set_real, do_step = raw.component, raw.set_real, raw.do_step
        get_real, get_boolean, check = raw.get_real, raw.get_boolean, slave.check
        sets = tuple((ctypes.addressof(vr), count, col * _DOUBLE) for vr, count, col in runs)
        nr, nb = len(self.real_outputs), len(self.boolean_outputs)
        a_r, a_b = ctypes.addressof(r_vr), ctypes.addressof(b_vr)
        rbase, rrow = self._real.ctypes.data, self._real.strides[0]
        bbase, brow = self._bool.ctypes.data, self._bool.strides[0]
        warn = FMI2_WARNING

        def step(k: int) -> None:
            t = k * h
            a = base + k * row
            for vr, count, off in sets:
                s = set_real(c, vr, count, a + off)
                if s > warn:
                    check(s, "fmi2SetReal", t)
            s = do_step(c, t, h, 1)
            if s > warn:
                check(s, "fmi2DoStep", t)
            if nr:
                s = get_real(c, a_r, nr, rbase + k * rrow)
                if s > warn:
                    check(s, "fmi2GetReal", t + h)
            if nb:
                s = get_boolean(c, a_b, nb, bbase + k * brow)
                if s > warn:
                    check(s, "fmi2GetBoolean", t + h)

        self._n, self._h = n, h
        return step

    def finish(self) -> np.ndarray:
        """Terminate the run; ``(n, len(channels))`` float64: the Real outputs, then the
        Boolean ones as 0.0 / 1.0."""
        assert self._slave is not None
        self._slave.terminate(self._n * self._h)
        out = np.column_stack([self._real, (self._bool[:, :len(self.boolean_outputs)] != 0)
                               .astype(float)])
        self._keep = None
        return out

    def run_over(self, data: np.ndarray, columns: Mapping[str, int], h: float) -> np.ndarray:
        """Step over the rows of a finished recording ``data`` (``(n, channels)`` float64):
        :meth:`start`, ``step(k)`` for every row, :meth:`finish`."""
        data = np.ascontiguousarray(data, dtype=float)
        step = self.start(columns, data.ctypes.data, data.strides[0], data.shape[0], h)
        for k in range(data.shape[0]):
            step(k)
        return self.finish()
