# Engine-investigation data set: the nominal identification run (same seed, excitation and noise)
# with the ECU's lambda feedback off (STFT/LTFT frozen), so fpw is not computed from the measured
# afr and the fuel->afr delay can be tested without feedback (benchmarks/engine_investigation.py).
name: nominal_open_loop
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: false, trim_limit: 0.25}
faults: []
injection: in_loop
noise: true
