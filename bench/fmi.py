"""Thin, checked FMI 2.0 co-simulation layer over FMPy's ``FMU2Slave``.

One :class:`Slave` owns one FMU instance: it extracts the FMU, loads its library, instantiates once
and frees on :meth:`Slave.close` (also from ``with``), whatever happened before.  Every FMI status
goes through :meth:`Slave.check`, the one place that turns a status above ``fmi2Warning`` into
:class:`~bench.errors.FmiStatusError` naming the call, the time and the status (with the FMU's last
log message).

For the master's inner loop, :meth:`Slave.raw` hands out the ``fmi2SetReal`` / ``fmi2GetReal`` /
``fmi2DoStep`` function pointers that ``FMU2Slave`` loaded, re-typed to take plain addresses, so a
step is a direct C call on preallocated buffers with no Python objects created for the arguments.
"""

from __future__ import annotations

import ctypes
import hashlib
import shutil
import tempfile
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from .errors import BenchError, FmiStatusError

__all__ = ["Slave", "RawApi", "Variable", "sha256", "FMI2_OK", "FMI2_WARNING", "FMI2_ERROR"]

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR = 0, 1, 2, 3

# PYFUNCTYPE: the call keeps the GIL (no release/re-acquire per call, ~20 % cheaper); these
# functions never block, and a logger callback from inside them re-enters on the same thread.
_SET_GET = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                             ctypes.c_void_p)
_DO_STEP = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                             ctypes.c_int)


# FMPy's native logger proxy (which formats the variadic message) keeps ONE Python logger for the
# whole process, so every instance shares one callback that routes messages by the
# componentEnvironment pointer (a per-Slave key) into that Slave's own bounded log.
_LOG_SINKS: dict[int, deque[str]] = {}


def _route_log(env: Any, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    sink = _LOG_SINKS.get(env or 0)
    if sink is not None:
        sink.append(message.decode("utf-8", "replace") if message else "")


_LOGGER: Any = None


def _logger() -> Any:
    global _LOGGER
    if _LOGGER is None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        _LOGGER = fmi2CallbackLoggerTYPE(_route_log)
    return _LOGGER


def _reclaim_logger() -> None:
    """Make the native proxy call :func:`_route_log` again.

    The proxy keeps the Python logger of the LAST ``addLoggerProxy`` call of the process, and
    FMPy's own instances (``fmpy.simulate_fmu``, ``FMU2Slave.instantiate``) install theirs: the
    messages of every :class:`Slave` instantiated before would then go to FMPy's logger and an
    error's detail ("step size must be an integer multiple ...") would be lost.  Installing ours
    through a scratch callbacks struct before each run restores the routing (our instances'
    structs already point at the proxy)."""
    from fmpy.fmi2 import fmi2CallbackFunctions
    from fmpy.logging import addLoggerProxy

    scratch = fmi2CallbackFunctions()
    scratch.logger = _logger()
    addLoggerProxy(ctypes.byref(scratch))


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file (the FMU provenance stored in dataset metadata)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass(frozen=True, slots=True)
class Variable:
    """A model variable: name, value reference, type (``Real`` / ``Integer`` / ``Boolean``...),
    causality."""

    name: str
    vr: int
    type: str
    causality: str
    start: str | None = None


@dataclass(frozen=True, slots=True)
class RawApi:
    """Direct function pointers of one instance, taking integer addresses.

    ``set_real(component, vr_address, n, values_address)``, ``get_real(...)`` and
    ``get_boolean(...)`` (into ``fmi2Boolean``, a C int, values) likewise, and
    ``do_step(component, t, h, 1)``; each returns the FMI status: anything above
    :data:`FMI2_WARNING` must go to :meth:`Slave.check`.
    """

    component: int
    set_real: Any
    get_real: Any
    do_step: Any
    get_boolean: Any = None


class Slave:
    """One FMI 2.0 co-simulation instance.

    Parameters
    ----------
    fmu : str or Path
        The ``.fmu`` archive.
    instance_name : str
        Shown in error messages.

    Notes
    -----
    Lifecycle: ``open()`` (extract, load, instantiate, once) -> for each run ``setup()``
    (``fmi2Terminate`` / ``fmi2Reset`` first when the instance has run or failed before, then
    ``fmi2SetupExperiment``), ``set_values(...)``, ``enter_initialization()``,
    ``exit_initialization()``, stepping through :meth:`raw`, ``terminate()`` -> ``close()``
    (terminate if needed, free the instance, unload, delete the extracted files).
    """

    def __init__(self, fmu: str | Path, instance_name: str) -> None:
        self.fmu = Path(fmu)
        self.name = instance_name
        self._fmu: Any = None
        self._dir: str | None = None
        # closed | instantiated | initialization | stepping | terminated | error
        self._state = "closed"
        self._log: deque[str] = deque(maxlen=20)
        self._callbacks: Any = None
        self._env: Any = None
        self.variables: dict[str, Variable] = {}
        self.model_identifier = ""

    # -- lifecycle ---------------------------------------------------------------------------
    def open(self) -> Slave:
        """Extract, load and instantiate (once per :class:`Slave`)."""
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions)

        if self._state != "closed":
            raise RuntimeError(f"{self.name}: already open")
        if not self.fmu.is_file():
            raise BenchError(f"{self.name}: FMU not found: {self.fmu}")
        try:
            self._dir = tempfile.mkdtemp(prefix=f"enginebench-{self.name}-")
            extract(str(self.fmu), self._dir)
            md = read_model_description(self._dir)
        except Exception as exc:  # FMPy raises bare Exception / zipfile errors
            self._cleanup_dir()
            raise BenchError(f"{self.name}: cannot read FMU {self.fmu}: {exc}") from None
        if md.fmiVersion != "2.0":
            self._cleanup_dir()
            raise BenchError(f"{self.name}: {self.fmu} is an FMI {md.fmiVersion} FMU; the bench "
                             "drives FMI 2.0 co-simulation FMUs")
        if md.coSimulation is None:
            self._cleanup_dir()
            raise BenchError(f"{self.name}: {self.fmu} is not a co-simulation FMU")
        self.model_identifier = md.coSimulation.modelIdentifier
        self.variables = {v.name: Variable(v.name, v.valueReference, v.type, v.causality,
                                           v.start) for v in md.modelVariables}
        try:
            self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._dir,
                                  modelIdentifier=self.model_identifier,
                                  instanceName=self.name)
        except Exception as exc:
            self._cleanup_dir()
            raise BenchError(f"{self.name}: cannot load the FMU library: {exc}") from None

        from fmpy.logging import addLoggerProxy

        self._env = ctypes.c_int(0)  # its address is this instance's routing key
        key = ctypes.addressof(self._env)
        _LOG_SINKS[key] = self._log
        cb = fmi2CallbackFunctions()
        cb.logger = _logger()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = key
        addLoggerProxy(ctypes.byref(cb))
        self._callbacks = cb
        try:
            self._fmu.instantiate(callbacks=cb, loggingOn=False)
        except Exception:
            self._unload()
            raise FmiStatusError("fmi2Instantiate", FMI2_ERROR, 0.0, self.name,
                                 self._last_log()) from None
        self._state = "instantiated"
        return self

    def close(self) -> None:
        """Terminate (if initialized), free the instance, unload the library, delete files."""
        if self._state == "closed":
            return
        try:
            if self._state in ("initialization", "stepping"):
                self._call("fmi2Terminate", 0.0, self._fmu.component)
        finally:
            try:
                self._fmu.fmi2FreeInstance(self._fmu.component)
            finally:
                self._state = "closed"
                self._unload()

    def __enter__(self) -> Slave:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            self.close()
        except FmiStatusError:
            if exc is None:  # don't mask the original error with a cleanup failure
                raise

    def _unload(self) -> None:
        try:
            if self._fmu is not None:
                self._fmu.freeLibrary()
        finally:
            self._fmu = None
            if self._env is not None:
                _LOG_SINKS.pop(ctypes.addressof(self._env), None)
            self._cleanup_dir()

    def _cleanup_dir(self) -> None:
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    # -- status ------------------------------------------------------------------------------
    def _last_log(self) -> str:
        return self._log[-1] if self._log else ""

    def check(self, status: int, function: str, time: float) -> None:
        """Raise :class:`FmiStatusError` if ``status`` is worse than ``fmi2Warning``."""
        if status > FMI2_WARNING:
            self._state = "error"  # FMI 2.0: only get, reset and free are allowed now
            raise FmiStatusError(function, status, time, self.name, self._last_log())

    def _call(self, function: str, time: float, *args: Any) -> None:
        self.check(self._fmu._functions[function](*args), function, time)

    # -- run phases --------------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        """Reset if a run happened before, then ``fmi2SetupExperiment``."""
        self._require("instantiated", "terminated", "initialization", "stepping", "error")
        _reclaim_logger()
        c = self._fmu.component
        if self._state in ("initialization", "stepping"):
            self._call("fmi2Terminate", start_time, c)
            self._state = "terminated"
        if self._state in ("terminated", "error"):
            self._call("fmi2Reset", start_time, c)
            self._state = "instantiated"
        self._call("fmi2SetupExperiment", start_time, c, 0, 0.0, start_time, 1, stop_time)

    def enter_initialization(self, time: float) -> None:
        self._require("instantiated")
        self._call("fmi2EnterInitializationMode", time, self._fmu.component)
        self._state = "initialization"

    def exit_initialization(self, time: float) -> None:
        self._require("initialization")
        self._call("fmi2ExitInitializationMode", time, self._fmu.component)
        self._state = "stepping"

    def terminate(self, time: float) -> None:
        self._require("stepping", "initialization")
        self._state = "terminated"
        self._call("fmi2Terminate", time, self._fmu.component)

    def _require(self, *states: str) -> None:
        if self._state not in states:
            raise RuntimeError(f"{self.name}: FMU is {self._state}; expected one of {states}")

    # -- values ------------------------------------------------------------------------------
    def vr(self, name: str) -> int:
        """Value reference of variable ``name``."""
        try:
            return self.variables[name].vr
        except KeyError:
            raise BenchError(f"{self.name}: the FMU {self.fmu.name} has no variable {name!r} "
                             "(see fmus/INTERFACE.md)") from None

    def start(self, name: str) -> float:
        """The start value of Real variable ``name`` in the model description."""
        var = self.variables.get(name)
        if var is None or var.start is None:
            raise BenchError(f"{self.name}: the FMU {self.fmu.name} has no start value for "
                             f"{name!r}")
        return float(var.start)

    def set_values(self, values: dict[str, float | int | bool], time: float) -> None:
        """Set variables by name, grouped by type, each call checked."""
        groups: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            self.vr(name)
            var = self.variables[name]
            vrs, vals = groups.setdefault(var.type, ([], []))
            vrs.append(var.vr)
            vals.append(value)
        for type_, (vrs, vals) in groups.items():
            vr_arr = (ctypes.c_uint * len(vrs))(*vrs)
            if type_ == "Real":
                arr: Any = (ctypes.c_double * len(vals))(*[float(v) for v in vals])
                fn = "fmi2SetReal"
            elif type_ in ("Integer", "Enumeration"):
                arr = (ctypes.c_int * len(vals))(*[int(v) for v in vals])
                fn = "fmi2SetInteger"
            elif type_ == "Boolean":
                arr = (ctypes.c_int * len(vals))(*[1 if v else 0 for v in vals])
                fn = "fmi2SetBoolean"
            else:
                raise BenchError(f"{self.name}: cannot set {type_} variables")
            self._call(fn, time, self._fmu.component, vr_arr, len(vrs), arr)

    def get_real(self, names: tuple[str, ...], time: float) -> np.ndarray:
        """``(len(names),)`` current values (checked; slow path, not for the inner loop)."""
        vrs = (ctypes.c_uint * len(names))(*[self.vr(n) for n in names])
        out = (ctypes.c_double * len(names))()
        self._call("fmi2GetReal", time, self._fmu.component, vrs, len(names), out)
        return np.array(out[:], dtype=float)

    def vr_array(self, names: tuple[str, ...]) -> ctypes.Array:
        """A preallocated ``c_uint`` array of the value references of ``names``."""
        return (ctypes.c_uint * len(names))(*[self.vr(n) for n in names])

    def raw(self) -> RawApi:
        """The direct function pointers for the inner loop (see :class:`RawApi`)."""
        self._require("initialization", "stepping")
        f = self._fmu._functions

        def retype(proto: Any, name: str) -> Any:
            return proto(ctypes.cast(f[name], ctypes.c_void_p).value)

        return RawApi(component=int(self._fmu.component), set_real=retype(_SET_GET, "fmi2SetReal"),
                      get_real=retype(_SET_GET, "fmi2GetReal"),
                      do_step=retype(_DO_STEP, "fmi2DoStep"),
                      get_boolean=retype(_SET_GET, "fmi2GetBoolean"))
