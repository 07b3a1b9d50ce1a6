# §VIII past the paper: the clog alone (recorded, gamma 0.7, whole record) under the joint monitor
# of both faults.  Isolation should name the clog only; on the engine it does not.
#
# Measured: both projected tests exceed their levels: clog 25,295 vs 47.7 and also bias 6353 vs
# 45.7 (139 x), with theta_hat(bias) 1.58 for a bias that is not there.  The same in all of seeds
# 1-8 (the projected bias test ends at 4.6-910 x its level).  Why: the clog's score is 1.49 x what
# the quadratic theory gives (the non-quadratic (gamma fpw)^2, clog_recorded.yaml), the excess does
# not lie along the information's clog column, and the projection onto the bias direction
# (1 - 0.981^2 = 3.8 % of its information left) magnifies it.  The paper's independence argument
# (zero cross partial, §VIII) would make this impossible; here it is the rule.  Detection is
# immediate: 4 samples after the 500-sample start-up (the onset is t = 0, hence `samples`).
extends: both_recorded.yaml
name: isolation_clog
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
expect:
  alarm: true
  detect_within: {samples: 510}
  slope_ratio: [1.35, 1.6]
  isolated: [bias, clog]     # a mis-isolation: the clog also reads as a bias
  theta_hat: {bias: [0.3, 3.5], clog: [0.7, 0.85]}
tags: [ci, paper]
