# Identification data set of the paper: 117,230 samples at 10 ms, identification profile (fmus/MODEL.md §4).
# All identification scenarios share seed 2026, so excitation and sensor noise are identical and only
# the fault differs.
# the paper's method (§VII): nominal simulation, then the recorded fpw divided by gamma = 0.7.
name: clog_recorded
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
injection: recorded
noise: true
