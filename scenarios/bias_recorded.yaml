# Identification data set of the paper: 117,230 samples at 10 ms, identification profile (fmus/MODEL.md §4).
# All identification scenarios share seed 2026, so excitation and sensor noise are identical and only
# the fault differs.
# the paper's method (§VI): nominal simulation, then 0.2 added to the recorded afr.
name: bias_recorded
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
injection: recorded
noise: true
