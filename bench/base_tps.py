"""Base throttle for a target manifold pressure: the calibrated lookup table of the bench.

The identification profile (fmus/MODEL.md §4) visits operating points given as (rpm, MAP); the
dyno holds the rpm, and the throttle that gives the MAP comes from this table, interpolated
bilinearly.  ``python -m bench.calibrate`` regenerates the table against the engine FMU (closed
loop, noise off, steady state); paste its output here.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RPM_GRID", "MAP_GRID", "TPS_TABLE", "PROVENANCE", "base_tps"]

RPM_GRID = np.array([650.0, 700.0, 1200.0, 1800.0, 2500.0, 3200.0])
MAP_GRID = np.array([35.0, 38.0, 55.0, 80.0])
# TPS [%] at (RPM_GRID[i], MAP_GRID[j]); output of `python -m bench.calibrate` (steady noise-free
# map_true, closed loop, Brent root to 1e-3 % TPS).
TPS_TABLE = np.array([
    [0.454, 0.993, 3.664, 8.442],
    [0.910, 1.471, 4.254, 9.235],
    [4.926, 5.686, 9.468, 16.280],
    [8.951, 9.915, 14.723, 23.417],
    [12.872, 14.038, 19.858, 30.426],
    [16.264, 17.605, 24.312, 36.534],
])
PROVENANCE = ("python -m bench.calibrate, 2026-12-14, engine.fmu sha256 "
              "559ac7c240f430c702b97ab2ff8b2fbe2e2d4186834c730ba4a966769b8107bc "
              "(three FMU revisions that day gave the same table to 2e-3 % TPS)")


def base_tps(rpm: float, map_kpa: float) -> float:
    """Throttle [%] that holds ``map_kpa`` at ``rpm`` in steady state.

    Parameters
    ----------
    rpm : float
        Within ``RPM_GRID``'s range.
    map_kpa : float
        Within ``MAP_GRID``'s range.

    Returns
    -------
    float
    """
    if not RPM_GRID[0] <= rpm <= RPM_GRID[-1]:
        raise ValueError(f"rpm {rpm} outside the calibrated base-TPS table "
                         f"[{RPM_GRID[0]:g}, {RPM_GRID[-1]:g}]")
    if not MAP_GRID[0] <= map_kpa <= MAP_GRID[-1]:
        raise ValueError(f"MAP {map_kpa} kPa outside the calibrated base-TPS table "
                         f"[{MAP_GRID[0]:g}, {MAP_GRID[-1]:g}]")
    per_rpm = np.array([np.interp(map_kpa, MAP_GRID, row) for row in TPS_TABLE])
    return float(np.interp(rpm, RPM_GRID, per_rpm))
