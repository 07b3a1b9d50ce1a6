"""Calibrate the base-TPS table (:mod:`bench.base_tps`) against the engine FMU.

For every (rpm, MAP target) of the table grid, find the throttle whose steady noise-free manifold
pressure ``map_true`` equals the target: closed-loop bench, dyno at the rpm, 6 s constant runs
(the manifold time constant is 0.1-0.45 s, §5.6), mean of the last second, root by Brent's method
on TPS in [0, 60] %.  Run ``python -m bench.calibrate`` and paste the printed table into
``bench/base_tps.py``.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from .base_tps import MAP_GRID, RPM_GRID
from .cosim import Bench
from .excitation import ConstantProfile, OperatingPoint
from .scenario import parse_scenario

__all__ = ["steady_map", "calibrate", "main"]

_SETTLE = """
name: calibrate-base-tps
duration: 6
noise: false
profile: {kind: constant, operating_point: {rpm: 1000, TPS: 5}}
"""


def steady_map(bench: Bench, rpm: float, tps: float) -> float:
    """Steady noise-free MAP [kPa] at ``rpm`` and ``tps`` (mean of the last second of 6 s)."""
    base = parse_scenario(_SETTLE, "<calibrate>")
    sc = dataclasses.replace(base, profile=ConstantProfile(
        operating_point=OperatingPoint(rpm=rpm, TPS=tps)))
    data = bench.run(sc, extra_channels=("map_true",), command="bench.calibrate")
    return float(data.column("map_true")[-100:].mean())


def calibrate(engine_fmu: str | Path, ecu_fmu: str | Path) -> np.ndarray:
    """The ``(len(RPM_GRID), len(MAP_GRID))`` table of base TPS [%].

    A target below the MAP at closed throttle gives 0 (the idle-air bypass alone exceeds it).
    """
    table = np.zeros((RPM_GRID.size, MAP_GRID.size))
    with Bench(engine_fmu, ecu_fmu) as bench:
        for i, rpm in enumerate(RPM_GRID):
            for j, target in enumerate(MAP_GRID):
                lo = steady_map(bench, rpm, 0.0) - target
                if lo >= 0:
                    table[i, j] = 0.0
                    continue
                table[i, j] = brentq(lambda tps: steady_map(bench, rpm, tps) - target, 0.0, 60.0,
                                     xtol=1e-3)
    return table


def main() -> int:
    """Print the calibrated table as Python source for ``bench/base_tps.py``."""
    import fmus

    from .fmi import sha256

    engine, ecu = fmus.ensure_fmu("engine"), fmus.ensure_fmu("ecu")
    table = calibrate(engine, ecu)
    print(f"# engine.fmu sha256 {sha256(engine)}")
    print("TPS_TABLE = np.array([")
    for row in table:
        print("    [" + ", ".join(f"{v:.3f}" for v in row) + "],")
    print("])")
    return 0


if __name__ == "__main__":
    sys.exit(main())
