# §VIII past the paper: the bias alone (recorded, 0.2, whole record) under the joint monitor of
# both faults.  Isolation must name the bias only.
#
# Measured: it does, narrowly: the projected bias test ends at 119 against its level 45.7
# (2.6 x), the projected clog test at 0.27.  With the -0.981 score correlation (nofault_both.yaml)
# the projected bias test keeps 3.8 % of the bias information, so its margin is thin: over seeds 1-8
# the projected bias test ends at 0.99-3.4 x its level (seed 4 just misses).  theta_hat(bias) 0.191
# and theta_hat(clog) 0.9993: with the clog absent the joint estimate is right.  The joint alarm
# comes at sample 2569 against the theory's least N 2792 (2 d.f. at the joint threshold 61.5;
# the 500 start-up samples included: the onset is t = 0); seeds 1-8: 0.85-0.96 x theory.
extends: both_recorded.yaml
name: isolation_bias
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
expect:
  alarm: true
  detect_within: {theory_factor: 0.95}
  slope_ratio: [0.95, 1.08]
  isolated: [bias]
  theta_hat: {bias: [0.18, 0.21], clog: [0.995, 1.005]}
tags: [ci, paper]
