# The mid-run clog of clog_midrun.yaml judged by the statistics made for an unknown onset: the
# window-limited GLR over the onset (L = 2000) and the sliding window (1000 samples), each against
# 3 x its NoFault maximum.  Measured (seed 2026): the GLR alarms 27 samples after the onset, the
# window statistic after 52, where the cumulative statistic needs 434 (it carries the 58,500
# fault-free samples before the onset; see clog_midrun.yaml).  Before the onset the data are the
# NoFault twin's, so neither alarms there.  Sweeps over the statistic; the other expectations of
# clog_midrun (slope, isolation, theta_hat) do not depend on it and are dropped here.
extends: clog_midrun.yaml
name: clog_midrun_glr
sweep:
  expect.statistic: [glr, window]
expect:
  alarm: true
  no_alarm_before: onset
  detect_within: {samples: 80}
  slope_ratio: null
  isolated: null
  theta_hat: null
tags: [ci, bench]
