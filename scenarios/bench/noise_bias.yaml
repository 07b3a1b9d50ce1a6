# A noise-level variation: paper/bias_recorded.yaml (afr + 0.2 recorded, whole record) with the afr
# sensor noise at 0.03 (the FMU default, the same data as the paper file), 0.1 and 0.3 AFR; each
# point has its own NoFault twin and model.
#
# Measured, for 0.03 / 0.1 / 0.3 AFR: I_s(b) 0.736 / 0.701 / 0.635 per AFR^2; NoFault maximum
# 19.6 / 16.6 / 14.4; slope / delta_s 1.063 / 1.048 / 1.059; alarm at 0.98 / 0.95 / 0.85 x the
# theory's least N (1934 / 1773 / 1743 samples, the 500 start-up samples included); theta_hat
# 0.1999 / 0.1999 / 0.1998.  A 10 x noisier sensor (100 x the variance) costs 14 % of the bias
# information: what limits I_s is not the sensor but the noise model's slow root, which absorbs a
# constant offset (DC gain of y -> nu 0.0325 at 0.03 AFR and 0.092 at 0.1 AFR, with R 0.00143 and
# 0.0122: benchmarks/engine_investigation.out.txt H3).  The paper's I_s = 100 at a 0.1 AFR
# innovation s.d. needs a DC gain near 1, a noise model without that root.
extends: ../paper/bias_recorded.yaml
name: noise_bias
sweep:
  engine.afr_noise_std: [0.03, 0.1, 0.3]
expect:
  detect_within: {theory_factor: 1.0}
  h0_max_below: 21
tags: [bench]
