# Open loop: paper/nominal.yaml with the ECU's lambda feedback off (STFT and LTFT frozen at 0), so
# fpw is not computed from the measured afr; the NoFault data and baseline of open_loop_bias.yaml
# and open_loop_clog.yaml, and a data set of benchmarks/engine_investigation.py (the fuel -> afr
# delay without feedback).  Plain simulation (no test sections) so that benchmark and
# `enginebench simulate` read it; as a virtual test it has no expectations: the NoFault run scored
# for both faults at the chi-square level, 23 alarm episodes, maximum 44.5.  Without the loop the
# afr sits at 14.92 on average (the ECU's dead-time table is 10 % short of the plant's), not 14.70.
name: nominal_open_loop
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: false, trim_limit: 0.25}
faults: []
injection: in_loop
noise: true
