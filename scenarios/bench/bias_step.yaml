# A bias that appears during the run: recorded afr + 0.3 from t = 5.00 s, the first sample the
# statistic scores (500-sample start-up), instead of over the whole record as in the paper.
#
# The theory's constant information per sample misses the step itself: at the onset the innovation
# jumps by the full 0.3 AFR (7.9 innovation s.d.) before the noise model's slow root absorbs the
# offset (its DC gain is 0.0325, nofault_bias.yaml), and W_U on the very first sample is about
# b^2 / R = 0.09 / 0.00143 = 63 (measured 58.5) against the threshold 2 x 19.6 = 39.2.  So the
# alarm is at the onset sample (delay 0) where the theory's least N is 860 samples; the same in all
# of seeds 1-8.  A step of 0.2 gives 25 (b^2 / R = 28) < 39 on the first sample, and a bias
# present from the start (paper/bias_recorded.yaml) has no step at all.  After the step the slope
# is the theory's again: slope / delta_s 1.042 (seeds 0.97-1.03), theta_hat 0.300.
extends: ../paper/nofault_bias.yaml
name: bias_step
faults:
  - {kind: afr_sensor_bias, size: 0.3, onset: 5.0}
injection: recorded
monitor:
  threshold: {h0_max_factor: 2}
expect:
  alarm: true
  detect_within: {samples: 0}
  slope_ratio: [0.95, 1.08]
  isolated: [bias]
  theta_hat: {bias: [0.295, 0.305]}
tags: [ci, bench]
