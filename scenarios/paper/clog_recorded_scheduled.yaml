# Figs. 4-7 on the scheduled baseline (#11): clog_recorded.yaml (recorded fpw / 0.7) with the delay
# schedule of nofault_bias_scheduled.yaml; threshold 3 x the NoFault maximum 7.1 = 21.3 (fixed
# delays: 75.2).  Slope / delta_s 1.31 (fixed delays 1.49; the paper 2.14): the scheduled model's
# fpw^2 term carries less of the non-quadratic log-likelihood.  Seeds 1-6: 1.20-1.35 (fixed delays
# 1.36-1.58); theta_hat 0.640-0.644.  The alarm comes 2 samples after the 500-sample start-up.
extends: clog_recorded.yaml
name: clog_recorded_scheduled
identify:
  delay_schedule: {inputs: all, features: [120/rpm, 1/maf]}
expect:
  alarm: true
  detect_within: {samples: 510}
  slope_ratio: [1.15, 1.45]
  isolated: [clog]
  theta_hat: {clog: [0.63, 0.66]}
  h0_max_below: 10
tags: [ci, paper, schedule]
