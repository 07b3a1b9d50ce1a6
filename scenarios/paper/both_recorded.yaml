# §VIII: both faults at once, the paper's way (recorded: afr + 0.2 and fpw / 0.7 over the whole
# record), scored jointly (2 d.f.) and isolated by the nuisance-projected tests, each against
# twice its own NoFault maximum; the joint threshold is 2 x 30.8 = 61.5.
#
# Measured: delta_s 12.1 (dominated by the clog), slope / delta_s 1.467 (seeds 1-8: 1.38-1.55: the
# clog's non-quadratic LLF, clog_recorded.yaml); alarm 4 samples after the 500-sample start-up;
# both projected tests far over their levels (bias 8063 vs 45.7, clog 25,295 vs 47.7).
#
# Where the engine differs: the paper's two tests are independent; here the scores correlate at
# -0.981 (nofault_both.yaml), and the joint one-step estimate of the bias is not the fault's size:
# theta_hat(bias) 1.78 for a true 0.2 (seeds 1-8: 0.70-3.25), theta_hat(clog) 0.765 for 0.7.  The
# clog's score exceeds what the quadratic theory gives (slope ratio 1.49), the excess is not along
# the information's clog column, and I^-1 with a -0.981 correlation turns it into a bias estimate.
# Detection and isolation hold; the bias estimate under a simultaneous clog is not to be read.
extends: nofault_both.yaml
name: both_recorded
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
injection: recorded
monitor:
  threshold: {h0_max_factor: 2}
expect:
  alarm: true
  detect_within: {samples: 510}
  slope_ratio: [1.35, 1.58]
  isolated: [bias, clog]
  theta_hat: {bias: [1.0, 3.5], clog: [0.7, 0.85]}
tags: [ci, paper]
