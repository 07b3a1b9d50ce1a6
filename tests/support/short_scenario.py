"""Short scenarios the bench's tests share.

:data:`CONSTANT`: 3 s at one operating point (300 samples, noise on) for the command-line tests
that simulate something small.  :data:`SHORT`: a 300 s identification profile with four operating
points (instead of the paper's fifteen), seed 3 — simulated in about a second, identified in one
or two — with :data:`CLOG`, the clog the suite's tests inject into it, and :data:`CLOG_CHECKS`, the
monitor rule and the expectations measured true on it.
"""

from __future__ import annotations

__all__ = ["CONSTANT", "SHORT", "CLOG", "CLOG_CHECKS"]

#: A whole scenario: 3 s at 1500 rpm, 8 % throttle.
CONSTANT = """\
name: short
seed: 4
duration: 3
profile: {kind: constant, operating_point: {rpm: 1500, TPS: 8}}
noise: true
"""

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
#: The paper's threshold rule and the expectations that hold on SHORT + CLOG (measured: detection
#: 0.35-0.4 s, theta_hat(clog) 0.89, slope / delta_s 0.42, NoFault maximum 6.0).
CLOG_CHECKS = """\
monitor:
  threshold: {h0_max_factor: 2.0}
expect:
  alarm: true
  no_alarm_before: onset
  detect_within: {seconds: 2}
  theta_hat: {clog: [0.85, 0.95]}
  slope_ratio: [0.25, 0.8]
  h0_max_below: 9
  isolated: [clog]
"""
