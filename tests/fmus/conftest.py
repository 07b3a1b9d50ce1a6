"""Fixtures for the FMU-level tests: build both FMUs once per session and drive them with FMPy.

The engine and ecu FMUs are each instantiated once per session (``FMU2Slave``) and reset
between uses, which is how the bench uses them and exercises ``fmi2Reset`` on every test.
"""

from __future__ import annotations

import ctypes
import pathlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

from fmus import ensure_fmu

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


# FMPy's logger proxy keeps one Python logger per process, so all instances share one
# callbacks structure and messages are routed by instance name.
_SINK: dict[str, list[tuple[int, str]]] = {}
_CALLBACKS: list[fmi2CallbackFunctions] = []


def _log(env: Any, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    name = instance.decode("utf-8", "replace") if instance else "?"
    _SINK.setdefault(name, []).append((status, message.decode("utf-8", "replace")))


def _callbacks() -> fmi2CallbackFunctions:
    if not _CALLBACKS:
        from fmpy.logging import addLoggerProxy

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(_log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        addLoggerProxy(ctypes.byref(cb))
        _CALLBACKS.append(cb)
    return _CALLBACKS[0]


class FmuSim:
    """One FMU instance driven step by step (FMPy ``FMU2Slave``), reused across runs.

    Parameters
    ----------
    path : pathlib.Path
        The ``.fmu`` file.
    unzip_dir : str
        Where it was extracted.
    """

    def __init__(self, path: pathlib.Path, unzip_dir: str) -> None:
        self.md = read_model_description(str(path))
        self.name = self.md.coSimulation.modelIdentifier
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.messages: list[tuple[int, str]] = []
        self._started = False
        self.t = 0.0
        _SINK[self.name] = self.messages
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip_dir, modelIdentifier=self.name,
                             instanceName=self.name)
        self.fmu.instantiate(callbacks=_callbacks())

    def start(self, **values: float | int | bool) -> "FmuSim":
        """Reset (if used before), set start values/parameters, and initialise at t = 0."""
        if self._started:
            self.fmu.reset()
        self._started = True
        self.messages.clear()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        self.t = 0.0
        return self

    def set(self, **values: float | int | bool) -> None:
        """Set variables by name."""
        for k, val in values.items():
            t = self.vars[k].type
            if t == "Real":
                self.fmu.setReal([self.vr[k]], [float(val)])
            elif t == "Integer":
                self.fmu.setInteger([self.vr[k]], [int(val)])
            else:
                self.fmu.setBoolean([self.vr[k]], [bool(val)])

    def get(self, name: str) -> float:
        """Value of one variable (Real, Integer or Boolean) as float."""
        t = self.vars[name].type
        if t == "Real":
            return float(self.fmu.getReal([self.vr[name]])[0])
        if t == "Integer":
            return float(self.fmu.getInteger([self.vr[name]])[0])
        return float(self.fmu.getBoolean([self.vr[name]])[0])

    def values(self, names: Sequence[str]) -> np.ndarray:
        """Real values of ``names``, shape (len(names),)."""
        return np.asarray(self.fmu.getReal([self.vr[n] for n in names]), dtype=float)

    def step(self, h: float, n: int = 1) -> None:
        """Advance n communication steps of size h."""
        for _ in range(n):
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t = round(self.t + h, 12)

    def run(self, duration: float, h: float, outputs: Sequence[str],
            inputs: Callable[[float], Mapping[str, float]] | None = None) -> dict[str, np.ndarray]:
        """Step for ``duration`` seconds and record ``outputs`` after every step.

        ``inputs(t)``, if given, returns the inputs to set before the step that starts at t.
        Returns arrays of shape (n_steps,) keyed by output name, plus ``'t'`` (end times).
        """
        n = int(round(duration / h))
        rec = np.empty((n, len(outputs)))
        ts = np.empty(n)
        vrs = [self.vr[o] for o in outputs]
        for k in range(n):
            if inputs is not None:
                self.set(**inputs(self.t))
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t = round(self.t + h, 12)
            ts[k] = self.t
            rec[k] = self.fmu.getReal(vrs)
        out = {o: rec[:, i] for i, o in enumerate(outputs)}
        out["t"] = ts
        return out


@pytest.fixture(scope="session")
def fmu_paths() -> dict[str, pathlib.Path]:
    """Both FMUs, built (if stale) once per session."""
    return {n: ensure_fmu(n) for n in ("engine", "ecu")}


@pytest.fixture(scope="session")
def unzipped(fmu_paths: dict[str, pathlib.Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Extracted FMU directories."""
    root = tmp_path_factory.mktemp("fmus")
    return {n: extract(str(p), unzipdir=str(root / n)) for n, p in fmu_paths.items()}


@pytest.fixture(scope="session")
def engine_sim(fmu_paths: dict[str, pathlib.Path], unzipped: dict[str, str]) -> Iterable[FmuSim]:
    """The engine FMU, instantiated once; call ``.start(**params)`` in each test."""
    s = FmuSim(fmu_paths["engine"], unzipped["engine"])
    yield s
    s.fmu.freeInstance()


@pytest.fixture(scope="session")
def ecu_sim(fmu_paths: dict[str, pathlib.Path], unzipped: dict[str, str]) -> Iterable[FmuSim]:
    """The ecu FMU, instantiated once; call ``.start(**params)`` in each test."""
    s = FmuSim(fmu_paths["ecu"], unzipped["ecu"])
    yield s
    s.fmu.freeInstance()


ENGINE_TO_ECU = ("maf", "rpm", "map", "afr", "Tcool")


def couple(engine: FmuSim, ecu: FmuSim, duration: float, outputs: Sequence[str],
           ecu_inputs: Callable[[float], Mapping[str, float]] | None = None,
           engine_inputs: Callable[[float], Mapping[str, float]] | None = None,
           h: float = 0.01) -> dict[str, np.ndarray]:
    """Closed loop engine + ECU, master algorithm of INTERFACE.md; both must be started.

    ``outputs`` are names of either FMU (engine names win). Returns arrays keyed by name plus 't'.
    """
    n = int(round(duration / h))
    e_names = [o for o in outputs if o in engine.vr]
    c_names = [o for o in outputs if o not in engine.vr]
    rec = {o: np.empty(n) for o in outputs}
    ts = np.empty(n)
    for k in range(n):
        fpw, sa = ecu.values(["fpw", "SA"])
        engine.set(fpw=fpw, SA=sa, **(engine_inputs(engine.t) if engine_inputs else {}))
        engine.step(h)
        ev = engine.values(ENGINE_TO_ECU)
        ecu.set(**dict(zip(ENGINE_TO_ECU, ev)), **(ecu_inputs(engine.t) if ecu_inputs else {}))
        ecu.step(h)
        ts[k] = engine.t
        for o, val in zip(e_names, engine.values(e_names)):
            rec[o][k] = val
        for o, val in zip(c_names, ecu.values(c_names)):
            rec[o][k] = val
    rec["t"] = ts
    return rec


@pytest.fixture(scope="session")
def coupled() -> Callable[..., dict[str, np.ndarray]]:
    """The :func:`couple` helper."""
    return couple
