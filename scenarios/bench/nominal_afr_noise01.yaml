# The NoFault data set with the afr sensor noise raised from the FMU default 0.03 AFR to 0.1 AFR
# (the paper-like innovation s.d.), same seed and excitation: a data set of
# benchmarks/engine_investigation.py (does the small sensor noise make AIC keep adding states?)
# and the twin of noise_bias.yaml's afr_noise_std=0.1 point.  Plain simulation (no test sections)
# so that benchmark and `enginebench simulate` read it; as a virtual test it has no expectations:
# scored for both faults at the chi-square level, 23 alarm episodes, maximum 54.3.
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
