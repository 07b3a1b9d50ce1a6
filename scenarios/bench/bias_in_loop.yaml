# The afr bias in the loop: the UEGO reads afr_true + 0.2 from the start and the ECU's lambda loop
# regulates the biased reading, so the engine really runs at afr_true 14.50 while the reading sits
# at the 14.70 target (means over 60 s - end: 14.502 and 14.702).  The same fault, model and
# threshold (2 x 19.6) as paper/bias_recorded.yaml; only the injection differs.
#
# Where the theory stops holding: the loop moves part of the fault out of the afr reading and into
# fpw (the trims add fuel to make the true mixture rich), which the model partly explains as an
# input effect, so the bias's score grows slower than delta_s = 0.0294: slope / delta_s 0.608 (the
# recorded fault: 1.06; seeds 1-8: 0.54-0.82) and theta_hat 0.151 for 0.2 (seeds 0.142-0.173).
# The alarm comes at sample 5526 (the 500 start-up samples included, the onset is t = 0), 2.86 x
# the theory's least N of 1934 (seeds 1-8: 1.7-2.7 x).  The paper only injects recorded faults.
extends: ../paper/nofault_bias.yaml
name: bias_in_loop
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
injection: in_loop
monitor:
  threshold: {h0_max_factor: 2}
expect:
  alarm: true
  detect_within: {theory_factor: 2.9}
  slope_ratio: [0.5, 0.85]
  isolated: [bias]
  theta_hat: {bias: [0.14, 0.18]}
  channel_mean:
    - {channel: afr, between: [60, 1172.29], range: [14.69, 14.71]}       # the reading: on target
    - {channel: afr_true, between: [60, 1172.29], range: [14.49, 14.51]}  # the engine: 0.2 rich
tags: [ci, bench]
