"""An FMU instance stepped sample by sample through FMPy's FMI 2.0 mirror, with its own logger
(shared by the export tests: tests/bench/test_export.py, test_export_schedule.py)."""

from __future__ import annotations

import ctypes
from pathlib import Path

import fmpy
import numpy as np
from fmpy import fmi2, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.logging import addLoggerProxy

__all__ = ["FmuStepper"]


class FmuStepper:
    """One FMU instance stepped sample by sample through FMPy's FMI 2.0 mirror."""

    def __init__(self, fmu: Path, tmp: Path) -> None:
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = fmpy.extract(str(fmu), unzipdir=str(tmp / f"x_{fmu.stem}"))
        self.h = float(self.md.defaultExperiment.stepSize)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir, instanceName="t",
                               modelIdentifier=self.md.coSimulation.modelIdentifier)
        # own callbacks: the FMU's log messages collected here, not printed
        self.messages: list[str] = []

        def log(component, instance, status, category, message):
            self.messages.append(message.decode("utf-8", "replace"))

        cb = fmi2.fmi2CallbackFunctions()
        cb.logger = fmi2.fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
        addLoggerProxy(ctypes.byref(cb))
        self._callbacks = cb  # kept alive as long as the instance
        self.slave.instantiate(callbacks=cb)

    def run(self, names, data, outputs, *, params=None, feedthrough=True) -> np.ndarray:
        s = self.slave
        s.reset()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for k, v in (params or {}).items():
            if isinstance(v, bool):
                s.setBoolean([self.vr[k]], [v])
            elif isinstance(v, int):
                s.setInteger([self.vr[k]], [v])
            else:
                s.setReal([self.vr[k]], [v])
        ivr = [self.vr[n] for n in names]
        ovr = [self.vr[n] for n in outputs]
        s.setReal(ivr, list(data[0]))
        s.exitInitializationMode()
        out = []
        for k in range(data.shape[0]):
            s.setReal(ivr, list(data[k]))
            if feedthrough:
                out.append(s.getReal(ovr))
                s.doStep(k * self.h, self.h)
            else:
                s.doStep(k * self.h, self.h)
                out.append(s.getReal(ovr))
        s.terminate()
        return np.array(out)

    def close(self) -> None:
        self.slave.freeInstance()
