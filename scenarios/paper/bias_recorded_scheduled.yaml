# Figs. 2-3 on the scheduled baseline (#11): bias_recorded.yaml (afr + 0.2, recorded) with the
# delay schedule of nofault_bias_scheduled.yaml.  The threshold is twice the NoFault maximum as
# there: 2 x 5.0 = 10.1 (the fixed-delay baseline: 2 x 19.6 = 39.2), so the alarm comes 420 samples
# (4.2 s) after the start-up against 1397 (14 s) with fixed delays; the theory's least N for power
# 0.9 at this threshold is 840 (delta_s = 0.2^2 I_s = 0.0236).  Slope / delta_s 1.054 (fixed delays
# 1.063); theta_hat 0.2008.  Seeds 1-6: slope / delta_s 1.024-1.083, alarm 173-1330 samples after the
# start-up (fixed delays: 175-1477).
extends: bias_recorded.yaml
name: bias_recorded_scheduled
identify:
  delay_schedule: {inputs: all, features: [120/rpm, 1/maf]}
expect:
  alarm: true
  detect_within: {theory_factor: 1.0}
  slope_ratio: [0.95, 1.1]
  isolated: [bias]
  theta_hat: {bias: [0.195, 0.205]}
  h0_max_below: 10
tags: [ci, paper, schedule]
