# The other noise variation: paper/bias_recorded.yaml (afr + 0.2 recorded, whole record) on the
# data set without MAF and MAP sensor noise (nominal_afr_noise_only.yaml, its NoFault twin).
# Measured: I_s(b) 0.736 (with the noise: 0.736), NoFault maximum 19.4 (19.6), slope / delta_s
# 1.062, alarm at 0.95 x the theory's least N of 1919 (the 500 start-up samples included),
# theta_hat 0.1998.  The maf noise that the ECU fuels on is not what hides the bias either.
extends: nominal_afr_noise_only.yaml
name: noise_bias_maf_map_off
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
injection: recorded
monitor:
  faults: [{name: bias, kind: output_bias, channel: afr}]
  burn_in: 500
  threshold: {h0_max_factor: 2}
expect:
  alarm: true
  detect_within: {theory_factor: 1.0}
  slope_ratio: [0.95, 1.08]
  isolated: [bias]
  theta_hat: {bias: [0.195, 0.205]}
  h0_max_below: 21
tags: [bench]
