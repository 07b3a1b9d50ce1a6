# A sweep over the clog size, recorded: fpw / gamma from t = 5.00 s, the first sample scored after
# the 500-sample start-up, so that the delay counts from where the statistic starts, as the theory
# does (unlike the bias, bias_step.yaml, the clog's onset gives no kick that beats the theory).
# Threshold 3 x 25.1.
#
# Measured for gamma = 0.98 / 0.95 / 0.9 / 0.8 / 0.7 / 0.5: the theory's least N 2029 / 325 / 82 /
# 21 / 10 / 4 samples, the alarm at 1.28 / 1.10 / 0.76 / 0.76 / 1.2 / 2.0 x it (8 samples against
# 4 for 0.5); slope / delta_s 1.08 / 1.09 / 1.15 / 1.31 / 1.49 / 1.39: the non-quadratic LLF of
# (gamma fpw)^2 matters more with the size (the paper's one point, 0.7: 2.14).  theta_hat
# 0.980 / 0.949 / 0.896 / 0.781 / 0.648 / 0.395: biased low by the same non-quadratic LLF.
extends: ../paper/nofault_clog.yaml
name: size_clog
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 5.0, ramp: 0}
injection: recorded
monitor:
  threshold: {h0_max_factor: 3}
sweep:
  faults[0].gamma: [0.98, 0.95, 0.9, 0.8, 0.7, 0.5]
expect:
  alarm: true
  detect_within: {theory_factor: 2.0}
  slope_ratio: [1.05, 1.52]
  isolated: [clog]
tags: [ci, bench]
