# The clog in open loop: injectors at gamma 0.7 from the start, no trims, so the engine runs at
# afr 21.3 (= 14.92 / 0.7; fmus/MODEL.md §5.10: 21.0 with a matched dead time).  Baseline: the
# open-loop NoFault twin, 500-sample start-up, threshold 3 x 14.5.
#
# Measured: slope / delta_s 2.085 (seeds 1-8: 1.85-2.18), close to the paper's 0.25 / 0.117 =
# 2.14 and above the closed loop's 1.49, with the afr 6.4 AFR lean of the NoFault data the model
# was identified on.  theta_hat 0.567 for 0.7 (seeds 0.557-0.592).
# I_s(gamma) 78.6 (closed loop 122, the paper 1.3).  Detected 2 samples after the start-up (the
# onset is t = 0, hence `samples`).
extends: nominal_open_loop.yaml
name: open_loop_clog
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
monitor:
  faults: [{name: clog, kind: input_gain, channel: fpw}]
  burn_in: 500
  threshold: {h0_max_factor: 3}
expect:
  alarm: true
  detect_within: {samples: 510}
  slope_ratio: [1.8, 2.25]
  isolated: [clog]
  theta_hat: {clog: [0.55, 0.6]}
  channel_mean:
    - {channel: afr, between: [60, 1172.29], range: [21.2, 21.45]}
tags: [bench]
