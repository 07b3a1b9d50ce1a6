# The clog hidden by the loop: injectors at gamma 0.7 from t = 5.00 s (the first scored sample),
# in the loop, with 50 % trim authority.  The trims make up the lost fuel (long-term cells +26 %,
# STFT +17 % on average after 60 s), so the afr reading stays at the target: mean 14.75 over
# 60 s - end (NoFault 14.70; fmus/MODEL.md §5.10).  The afr alone does not show the clog; the
# monitor does, from the fpw -> afr relation.
#
# Measured: the alarm 35 samples after the onset (seeds 1-8: 34-35) against the theory's least N
# of 10: the clog acts on the fuel, which reaches the UEGO after the transport delay (29-32
# samples at the 650 rpm warm idle where the onset falls, benchmarks/engine_investigation.out.txt
# H2), and the theory knows no delay.  slope / delta_s 1.175 (seeds 1.10-1.29), less than the
# recorded clog's 1.49 (there fpw jumps by 1/0.7 at once; here the trims raise it over the LTFT's
# 30 s and hold the afr on target); theta_hat 0.687 (seeds 0.682-0.691).  Threshold 3 x 25.1 (the
# paper's clog rule).  Base of clog_in_loop.yaml.
extends: ../paper/nofault_clog.yaml
name: clog_in_loop_trim50
ecu: {closed_loop: true, trim_limit: 0.5}
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 5.0, ramp: 0}
injection: in_loop
monitor:
  threshold: {h0_max_factor: 3}
expect:
  alarm: true
  detect_within: {samples: 36}
  slope_ratio: [1.08, 1.32]
  isolated: [clog]
  theta_hat: {clog: [0.675, 0.70]}
  channel_mean:
    - {channel: afr, between: [60, 1172.29], range: [14.70, 14.80]}   # hidden: on target
    - {channel: ltft, between: [60, 1172.29], range: [0.24, 0.29]}    # the loop learned it
tags: [ci, bench]
