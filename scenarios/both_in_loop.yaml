# Identification data set of the paper: 117,230 samples at 10 ms, identification profile (fmus/MODEL.md §4).
# All identification scenarios share seed 2026, so excitation and sensor noise are identical and only
# the fault differs.
# bias +0.2 and clog 0.7 together, 50 % trim authority (trim ~ +46 %).
name: both_in_loop
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.5}
faults:
  - {kind: afr_sensor_bias, size: 0.2, onset: 0.0}
  - {kind: injector_clog, gamma: 0.7, onset: 0.0, ramp: 0}
injection: in_loop
noise: true
