# Figs. 2-3 on the better baseline for the bias (#11): bias_recorded.yaml (afr + 0.2, recorded)
# with the model of nofault_bias_cross_scheduled.yaml (cross basis, delay schedule).  The rule of
# bias_recorded.yaml, twice the NoFault maximum, gives 2 x 2.2 = 4.4, under the chi-square(1) 1 %
# level, so the threshold is that level, 6.63 (with the fixed-delay quadratic baseline: 2 x 19.6 =
# 39.2): the paper's regime, where the chi-square theory sets the threshold.  The alarm comes 131
# samples (1.3 s) after the start-up, against 1397 (14 s) with fixed delays; the theory's least N
# for power 0.9 at 6.63 is 375 (delta_s = 0.2^2 I_s = 0.0397; mean path 142).  Slope / delta_s
# 1.003 (fixed delays 1.063); theta_hat 0.1988.  Seeds 1-6: slope / delta_s 0.96-1.00, alarm 40-317 samples after the start-up (fixed delays:
# 175-1477).
extends: bias_recorded.yaml
name: bias_recorded_cross_scheduled
identify:
  basis: cross
  delay_schedule: {inputs: all, features: [120/rpm, 1/maf]}
expect:
  alarm: true
  detect_within: {theory_factor: 1.0}
  slope_ratio: [0.95, 1.05]
  isolated: [bias]
  theta_hat: {bias: [0.195, 0.205]}
  h0_max_below: 6.63
tags: [ci, paper, schedule]
