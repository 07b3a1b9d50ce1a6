# A bias near the detectability limit: recorded afr + 0.03 over the whole record (the paper's fault
# / 6.7).  delta_s = 0.03^2 x 0.736 = 6.6e-4 per sample, so the theory's least N at the threshold
# 2 x 19.6 is 85,956 samples of the 116,730 scored: the record is just long enough.
#
# Measured: the alarm at sample 78,599 (the 500 start-up samples included), 0.91 x the theory
# (seeds 1-8: 0.29-0.97 x); theta_hat 0.0299.  The slope is no longer the theory's:
# slope / delta_s 1.368 (seeds 1-8: 0.74-1.34), because at this size the fault's score is of the
# order of the mismodelling's (the NoFault statistic wanders up to 19.6): the cross term of the two
# adds about 0.011 / b to the ratio on this seed (size_bias.yaml: 1.235 at 0.05, 1.123 at 0.1,
# 1.063 at 0.2, 1.032 at 0.4), with a sign and size that change with the seed.
extends: ../paper/bias_recorded.yaml
name: small_bias
faults:
  - {kind: afr_sensor_bias, size: 0.03, onset: 0.0}
expect:
  detect_within: {theory_factor: 0.95}
  slope_ratio: [1.25, 1.45]     # the mismodelling's share; not the theory (see above)
  theta_hat: {bias: [0.028, 0.032]}
tags: [bench]
