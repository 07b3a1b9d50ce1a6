"""The short engine scenario the suite's tests share: a 300 s identification profile with four
operating points (instead of the paper's fifteen), seed 3 — simulated in about a second,
identified in one or two — and the clog they inject into it."""

from __future__ import annotations

__all__ = ["SHORT", "CLOG"]

#: Seed, sample time, length and profile (top-level YAML keys, no name).
SHORT = """\
seed: 3
sample_time: 0.01
samples: 30000
profile: {kind: identification, idle_time: 30, rpm_grid: [1200, 2500], map_grid: [40, 70],
          block_time: 50, tipins: 2}
"""
#: An injector clog gamma = 0.7 in the loop from 200 s.
CLOG = "faults:\n  - {kind: injector_clog, gamma: 0.7, onset: 200, ramp: 0}\n"
