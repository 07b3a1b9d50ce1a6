# A sweep over the bias size, recorded over the whole record as in paper/bias_recorded.yaml (0.2;
# small_bias.yaml is 0.03), threshold 2 x 19.6.
#
# Measured for b = 0.05 / 0.1 / 0.4: the theory's least N 30,944 / 7736 / 484 samples, the alarm
# at 1.08 / 1.88 / 1.72 x it (the delay includes the 500 start-up samples, the onset being t = 0:
# for 0.4 that is 500 of its 834 samples; 0.1 is the slow one, the mismodelling's wander of W_U
# against it); slope / delta_s 1.235 / 1.123 / 1.032, i.e. 1 + ~0.012 / b: the cross term of the
# fault's score with the mismodelling's (small_bias.yaml), vanishing with the size; theta_hat
# exact (0.0499 / 0.0999 / 0.3999).
extends: ../paper/nofault_bias.yaml
name: size_bias
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
injection: recorded
monitor:
  threshold: {h0_max_factor: 2}
sweep:
  faults[0].size: [0.05, 0.1, 0.4]
expect:
  alarm: true
  detect_within: {theory_factor: 1.9}
  slope_ratio: [1.0, 1.26]
  isolated: [bias]
tags: [bench]
