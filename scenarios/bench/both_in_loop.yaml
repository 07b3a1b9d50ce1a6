# Both faults in the loop from the start, 50 % trim authority: paper/both_recorded.yaml injected
# in the loop.  The ECU follows the biased reading and makes up the clog: afr reads 14.77 and the
# engine runs at afr_true 14.57 (60 s - end).  Detected 7 samples after the 500-sample start-up
# (the onset is t = 0); slope / delta_s 1.146 (seeds 1-8: 1.10-1.26).  Isolation names both (in
# seed 2 only the clog).  theta_hat is not checked: theta_hat(bias) 0.80 here and 0.05-2.5 over
# seeds 1-8, the joint estimate of the bias under a clog is not its size (paper/both_recorded.yaml).
extends: ../paper/nofault_both.yaml
name: both_in_loop
ecu: {closed_loop: true, trim_limit: 0.5}
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
injection: in_loop
monitor:
  threshold: {h0_max_factor: 2}
expect:
  alarm: true
  detect_within: {samples: 510}
  slope_ratio: [1.08, 1.3]
  isolated: [bias, clog]
  channel_mean:
    - {channel: afr, between: [60, 1172.29], range: [14.72, 14.82]}
    - {channel: afr_true, between: [60, 1172.29], range: [14.52, 14.62]}
tags: [bench]
