# Engine-investigation data set: the nominal identification run (same seed and excitation) with the
# afr sensor noise raised from the FMU default 0.03 to 0.1 AFR (paper-like innovation s.d.), to see
# whether the small surrogate noise is why AIC keeps adding states (benchmarks/engine_investigation.py).
name: nominal_afr_noise01
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
engine: {afr_noise_std: 0.1}
faults: []
injection: in_loop
noise: true
