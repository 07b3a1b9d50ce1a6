# Figs. 2-3: the paper's afr bias fault, made its way (recorded mode, §VI): the NoFault record with
# 0.2 added to the recorded afr over the whole record, scored with the NoFault model; threshold
# twice the NoFault maximum (the paper's rule for the bias): 2 x 19.6 = 39.2 (the paper: 46).
#
# Where the theory holds: the statistic is linear in b, so W_U grows at delta_s = 0.2^2 I_s per
# sample.  Measured slope / delta_s 1.063 (the paper: 4 / 4 = 1.00; seeds 1-8: 0.96-1.05) and the
# one-step estimate theta_hat 0.1999 (all seeds 0.200).
#
# Where the engine differs: delta_s = 0.04 x 0.736 = 0.0294 per sample, not the paper's
# 0.04 x 100 = 4 (nofault_bias.yaml says why), so detection takes 136 x longer: the theory's least
# N (noncentral chi-square, power 0.9, eq. 20) is 1934 samples; the alarm comes at sample 1897
# (1397 after the 500-sample start-up; the paper: 10 samples after its 29).  The suite counts the
# delay from the onset (here t = 0, inside the start-up), so the 500 start-up samples are in the
# 1897: theory_factor 1.0 is 0.98 measured (seeds 1-8: 0.94-1.46).
extends: nofault_bias.yaml
name: bias_recorded
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
injection: recorded
monitor:
  threshold: {h0_max_factor: 2}
expect:
  alarm: true
  detect_within: {theory_factor: 1.0}
  slope_ratio: [0.95, 1.08]
  isolated: [bias]
  theta_hat: {bias: [0.195, 0.205]}
tags: [ci, paper]
