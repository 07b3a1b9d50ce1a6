"""Base throttle for a target manifold pressure: the calibrated lookup table of the bench.

The identification profile (engine-model.md §4) visits operating points given as (rpm, MAP); the
dyno holds the rpm, and the throttle that gives the MAP comes from this table, interpolated
bilinearly.  ``python -m bench.calibrate`` regenerates the table against the engine FMU (closed
loop, noise off, steady state); paste its output here.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RPM_GRID", "MAP_GRID", "TPS_TABLE", "PROVENANCE", "base_tps"]

RPM_GRID = np.array([650.0, 700.0, 1200.0, 1800.0, 2500.0, 3200.0])
MAP_GRID = np.array([35.0, 38.0, 55.0, 80.0])
# TPS [%] at (RPM_GRID[i], MAP_GRID[j]).
TPS_TABLE = np.array([
    [2.0, 2.3, 4.0, 8.0],
    [2.1, 2.4, 4.2, 8.5],
    [3.0, 3.4, 5.8, 11.0],
    [4.0, 4.5, 7.5, 14.0],
    [5.0, 5.6, 9.5, 18.0],
    [6.0, 6.7, 11.5, 22.0],
])
PROVENANCE = "provisional estimate, not yet calibrated against the engine FMU"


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
