# Figs. 4-7 on the scheduled baseline (#11): clog_recorded.yaml (recorded fpw / 0.7), the quadratic
# basis with the delay schedule v(t) = c1 120/rpm + c2 / maf on every input (as
# nofault_bias_cross_scheduled.yaml, there with the cross basis); threshold 3 x the NoFault maximum
# 7.1 = 21.3 (fixed delays: 75.2).  Slope / delta_s 1.31 (fixed delays 1.49; the paper 2.14): the
# scheduled model's fpw^2 term carries less of the non-quadratic log-likelihood (with the cross
# basis the slope ratio is 7.0 and theta_hat 0.81: its fpw products make the log-likelihood far
# from quadratic in gamma, so the clog keeps the quadratic basis).  Seeds 1-6: 1.20-1.35 (fixed
# delays 1.36-1.58); theta_hat 0.640-0.644.  The alarm comes 2 samples after the start-up.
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
