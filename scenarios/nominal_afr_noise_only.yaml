# Engine-investigation data set: the nominal identification run (same seed and excitation) with the
# MAF and MAP sensor noise off (afr noise kept at the FMU default 0.03 AFR), to see how much of the
# slow afr model error comes from the ECU fuelling on noisy maf (benchmarks/engine_investigation.py).
name: nominal_afr_noise_only
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
engine: {maf_noise_rel: 0.0, map_noise_std: 0.0}
faults: []
injection: in_loop
noise: true
