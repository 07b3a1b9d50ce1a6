# Identification data set of the paper: 117,230 samples at 10 ms, identification profile (fmus/MODEL.md §4).
# All identification scenarios share seed 2026, so excitation and sensor noise are identical and only
# the fault differs.
# injector clog gamma 0.7 with 50 % trim authority: the loop hides the clog from afr (trim ~ +45 %).
name: clog_in_loop_trim50
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.5}
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
injection: in_loop
noise: true
