# Figs. 4-7: the paper's injector clog, made its way (recorded mode, §VII): the NoFault record with
# the recorded fpw divided by gamma = 0.7 over the whole record (so theta* = 0.7, dtheta = -0.3);
# threshold three times the NoFault maximum (the paper's rule for the clog): 3 x 25.1 = 75.2 (the
# paper: 189).
#
# The non-quadratic LLF: W_U grows faster than delta_s = 0.3^2 I_s because (gamma fpw)^2 makes the
# log-likelihood non-quadratic in gamma (§VII).  Measured slope / delta_s 1.489 (16.4 / 11.0; the
# slope of the exact mean shift of the innovations is 16.3, engine_monitoring_replication.out.txt);
# the paper: 0.25 / 0.117 = 2.14.  Seeds 1-8: 1.36-1.58.  The one-step estimate is pulled the same
# way: theta_hat 0.648 for 0.7 (seeds 0.640-0.655).
#
# Where the engine differs: I_s(gamma) = 122 (the paper: 1.3), so delta_s = 11.0 per sample (the
# paper: 0.117) and the theory's least N is 10 samples: the alarm comes 5 samples after the
# 500-sample start-up (the paper: 500 samples after the fault).  The delay is counted from the
# onset t = 0 (inside the start-up), hence `samples: 510` = start-up + the theory's 10 rather than
# a theory_factor (that would read 50).  Seeds 1-8: 500-505.
#
# Fig. 6: the monitor also computes the Huber-robust statistic (outliers in the per-sample gradient
# down-weighted), which the report draws beside the plain one.
extends: nofault_clog.yaml
name: clog_recorded
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
injection: recorded
monitor:
  threshold: {h0_max_factor: 3}
  robust: true
expect:
  alarm: true
  detect_within: {samples: 510}
  slope_ratio: [1.33, 1.6]
  isolated: [clog]
  theta_hat: {clog: [0.635, 0.66]}
tags: [ci, paper]
