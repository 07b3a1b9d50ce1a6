# The NoFault data set with the MAF and MAP sensor noise off (afr noise kept at 0.03 AFR), same
# seed and excitation: a data set of benchmarks/engine_investigation.py (how much of the slow afr
# model error comes from the ECU fuelling on noisy maf) and the twin of
# noise_bias_maf_map_off.yaml.  Plain simulation (no test sections) so that benchmark and
# `enginebench simulate` read it; as a virtual test it has no expectations: scored for both faults
# at the chi-square level, 11 alarm episodes, maximum 30.4.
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
