# Identification data set of the paper: 117,230 samples at 10 ms, identification profile (fmus/MODEL.md §4).
# All identification scenarios share seed 2026, so excitation and sensor noise are identical and only
# the fault differs.
# injector clog gamma 0.7 from the start; the 25 % trim cap leaves the engine lean (afr ~17).
name: clog_in_loop
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
injection: in_loop
noise: true
