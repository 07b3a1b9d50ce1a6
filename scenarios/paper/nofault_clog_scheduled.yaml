# Fig. 4 on the scheduled baseline (#11): nofault_clog.yaml with the delay schedule of
# nofault_bias_cross_scheduled.yaml (v(t) = c1 120/rpm + c2 / maf on every input; there with the
# cross basis, here the quadratic).  NoFault maximum of the clog test 7.1 (fixed delays: 25.1; the
# paper: 63), just over the chi-square(1) 1 % level 6.63.  Seeds 1-6: 3.2, 15.0, 5.4, 11.5, 12.7,
# 7.4 (fixed delays: 8.2, 9.2, 4.6, 25.1, 11.3, 12.3).  I_s(gamma) = 88.8 (fixed delays: 122).
extends: nofault_clog.yaml
name: nofault_clog_scheduled
identify:
  delay_schedule: {inputs: all, features: [120/rpm, 1/maf]}
expect:
  alarm: true
  h0_max_below: 10
tags: [ci, paper, schedule]
