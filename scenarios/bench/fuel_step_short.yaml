# The closed-loop fuel step of fmus/MODEL.md §5.9 as a scenario (the same experiment as
# tests/bench/test_bench_cosim.py::test_check9_fuel_step_closed_loop), noise off: 10 s at the steady
# point 2000 rpm / 12 % TPS (the former constant_short scenario), then a +20 % fuel multiplier
# after the ECU's trims at 10 s, to 40 s.
#
# Measured: afr 14.700 over 2-10 s; the step drives it rich (mean 13.59 over 10-10.5 s, minimum
# 12.9; open loop would settle at 14.7 / 1.2 = 12.25), the STFT pulls it back within 2 s (14.699
# over 12-20 s, 14.700 over 20-40 s) and the LTFT takes over (-9.1 % over 35-40 s, STFT -6.7 %).
# The total trim settles at -15.2 %, not §5.9's -16.7 %: with the default dead-time mismatch it is
# about 1/1.2 - 1 plus the +1.7 % the loop already held before the step (the relation
# 1 + T = 1/g + T_0 of fmus/MODEL.md §5.10); the suite cannot check it (no trim_total channel).
#
# A virtual test always identifies and monitors a baseline: here the run is its own NoFault twin,
# identified from fpw and maf only (linear, no delays: the other inputs are constant, and with
# noise off the delay tests' regressors are collinear).  The monitoring part is not what this file
# tests; its threshold is 2 x the NoFault maximum so the report shows no chi-square alarms on
# noise-free data.
name: fuel_step_short
seed: 1
sample_time: 0.01
duration: 40
profile:
  kind: steps
  steps:
    - {time: 0, rpm: 2000, TPS: 12}
    - {time: 10, fuel_multiplier: 1.2}
noise: false
identify: {inputs: "fpw,maf", basis: linear, delays: none}
monitor:
  threshold: {h0_max_factor: 2}
expect:
  channel_mean:
    - {channel: afr, between: [2, 10], range: [14.69, 14.71]}     # the steady point
    - {channel: afr, between: [10, 10.5], range: [13.0, 14.0]}    # rich after the step
    - {channel: afr, between: [20, 40], range: [14.69, 14.71]}    # back on target
    - {channel: ltft, between: [35, 40], range: [-0.11, -0.07]}   # learned by the LTFT
    - {channel: stft, between: [35, 40], range: [-0.08, -0.05]}
tags: [ci, bench]
