# The afr bias in open loop: with the lambda loop off the ECU never reads the afr, so the in-loop
# bias is exactly the recorded one (afr reads 15.12 = afr_true 14.92 + 0.2).  Baseline: the
# open-loop NoFault twin (nominal_open_loop.yaml), 500-sample start-up, threshold 2 x 10.7.
#
# The theory holds again (compare bias_in_loop.yaml): slope / delta_s 1.094 (seeds 1-8:
# 0.97-1.04), theta_hat 0.2001; the alarm at sample 1826 (the 500 start-up samples included), 0.78
# x the theory's least N 2356 (seeds 0.69-0.92).  The open-loop model has half the closed loop's
# bias information: I_s(b) 0.372 (closed loop 0.736, the paper 100; seeds 1-8: 0.24-0.48).
extends: nominal_open_loop.yaml
name: open_loop_bias
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
monitor:
  faults: [{name: bias, kind: output_bias, channel: afr}]
  burn_in: 500
  threshold: {h0_max_factor: 2}
expect:
  alarm: true
  detect_within: {theory_factor: 0.8}
  slope_ratio: [0.95, 1.12]
  isolated: [bias]
  theta_hat: {bias: [0.195, 0.205]}
  channel_mean:
    - {channel: afr, between: [60, 1172.29], range: [15.09, 15.15]}
    - {channel: afr_true, between: [60, 1172.29], range: [14.89, 14.95]}
tags: [bench]
