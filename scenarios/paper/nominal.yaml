# The paper's NoFault data set (§VI-VII "NoFault"): the identification profile, 117,230 samples at
# 10 ms (fmus/MODEL.md §4), closed loop with the 25 % trim cap, sensor noise on, seed 2026.  Every
# identification scenario of the catalogue has this seed, so excitation and noise are identical and
# only the fault (or the one setting a file names) differs; this is the NoFault twin, and so the
# baseline model (21 states, quadratic basis, delays removed), of every file with the closed loop
# and the 25 % cap.
#
# No test sections on purpose: it is the base every paper file extends, and the benchmarks
# (engine_investigation.py, engine_monitoring_replication.py) simulate it.  As a virtual test it has
# no expectations: it is the NoFault run scored for both faults at the chi-square(2) 1 % level 9.21
# after the default start-up (402 samples): 29 alarm episodes, maximum 30.8, i.e. mismodelling.
# The checks on it are in nofault_bias.yaml (Fig. 2), nofault_clog.yaml (Fig. 4), nofault_both.yaml,
# and the paper's Fig. 1 (the order AIC chooses for each basis, with and without the delays
# removed) in fig1_linear.yaml, fig1_quadratic.yaml and fig1_cubic.yaml.
name: nominal
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
faults: []
injection: in_loop
noise: true
