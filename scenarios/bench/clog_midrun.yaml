# A fault starting mid-run with an unknown onset: the clog (gamma 0.7, in the loop, 25 % cap) from
# t = 585 s (sample 58,500, fmus/MODEL.md §4.6; the embedded default scenario's simulation).
# Scored for the clog with the cumulative statistic, a sliding window of 1000 samples and the
# window-limited GLR over the onset (L = 2000), each against 3 x its NoFault maximum.
#
# Measured: before the onset the data are the twin's, so no alarm; after it the GLR alarms 27
# samples after the onset (threshold 313), the window statistic after 52, the cumulative one after
# 434 (4.34 s; seeds 1-8: 1.3-6.5 s).  The cumulative statistic sums the scores from the start:
# after k fault samples W_U ~ k^2 s / (N0 + k), with s ~ 16 the clog's slope per sample
# (paper/clog_recorded.yaml) and N0 = 58,000 fault-free samples before it, so it needs about
# sqrt(h N0 / s) = sqrt(75 x 58,000 / 16) ~ 520 samples where the theory (which counts from the
# onset) says 10; for the same reason its fitted slope after the onset is 0.78 delta_s
# (seeds 0.64-0.84), and theta_hat 0.823 is the record's average (58,500 x 1 + 58,730 x 0.648) /
# 117,230 = 0.824.  The expectations here judge the cumulative statistic; clog_midrun_glr.yaml
# judges the GLR and the window statistic on the same data.
extends: ../paper/nofault_clog.yaml
name: clog_midrun
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 585.0, ramp: 0}
injection: in_loop
monitor:
  window: 1000
  glr_window: 2000
  threshold: {h0_max_factor: 3}
expect:
  alarm: true
  no_alarm_before: onset
  detect_within: {seconds: 4.5}
  slope_ratio: [0.6, 0.86]
  isolated: [clog]
  theta_hat: {clog: [0.80, 0.85]}
tags: [ci, bench]
