# A clog near the detectability limit: recorded fpw / 0.99 over the whole record (dtheta -0.01, the
# paper's / 30).  delta_s = 0.01^2 x 122 = 0.0122 per sample, the theory's least N at 3 x 25.1 is
# 8113 samples.
#
# Measured: the alarm at sample 13,981 (the 500 start-up samples included), 1.72 x the theory
# (seeds 1-8: 0.96-1.88 x): at this size the mismodelling's wander of W_U (NoFault maximum 25.1)
# delays the crossing.  slope / delta_s 1.126 (seeds 0.97-1.11): at this size the non-quadratic
# part is small (size_clog.yaml: 1.08 at 0.98, 1.49 at the paper's 0.7) and the rest is the
# mismodelling's cross term, as for small_bias.yaml; theta_hat 0.98995.
extends: ../paper/clog_recorded.yaml
name: small_clog
faults:
  - {kind: injector_clog, gamma: 0.99, onset: 0.0, ramp: 0}
expect:
  detect_within: {theory_factor: 1.75}
  slope_ratio: [0.95, 1.15]
  theta_hat: {clog: [0.988, 0.992]}
tags: [bench]
