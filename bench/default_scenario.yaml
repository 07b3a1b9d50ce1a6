# The embedded default of `enginebench` with no arguments: the paper-sized identification data set
# (117,230 samples at 10 ms) with an injector clog in the loop from mid-run (t_fault = 585 s, §4).
name: default
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 585.0, ramp: 0}
injection: in_loop
noise: true
