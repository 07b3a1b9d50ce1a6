# The clog exposed by the 25 % trim cap: clog_in_loop_trim50.yaml with trim_limit 0.25 (the
# ECU's default).  The trims cannot make up 1/0.7 - 1 = 43 %, so the engine runs lean: afr mean
# 17.0 over 60 s - end (fmus/MODEL.md §5.10: 16.8 +- 0.1 at a steady point).
#
# Measured: the alarm 35 samples after the onset (seeds 1-8: 34-35; the transport delay, see the
# base file), slope / delta_s 1.502 (seeds 1.35-1.62; the recorded clog's non-quadratic 1.49
# again), theta_hat 0.646 (seeds 0.638-0.664).
extends: clog_in_loop_trim50.yaml
name: clog_in_loop
ecu: {trim_limit: 0.25}
expect:
  slope_ratio: [1.33, 1.65]
  theta_hat: {clog: [0.63, 0.67]}
  channel_mean:
    - {channel: afr, between: [60, 1172.29], range: [16.9, 17.1]}     # exposed: lean
tags: [ci, bench]
