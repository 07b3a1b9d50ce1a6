# The main job (`enginebench` with no arguments): the embedded default scenario as a whole virtual
# test.  The paper-sized identification data set (117,230 samples at 10 ms, fmus/MODEL.md §4) with
# an injector clog gamma = 0.7 in the loop from 585 s; the baseline is its NoFault twin (the same
# scenario and seed with faults: []), identified with the paper's quadratic basis; the threshold is
# the paper's rule, twice each statistic's maximum on the NoFault data (§VI-VII).
#
# What the bench does here (numbers from `enginebench run` on this file): the NoFault maximum of
# W_U is about 31 (chi-square level 9.2: the engine model is mismodelled, see the monitor notes in
# the README), so the threshold is about 62; the clog is detected 3.2 s after its onset (the fuel
# takes 5-34 samples to reach the UEGO and the ECU's trim reacts), against a theoretical least N of
# a few samples for a fault that acts at once on the data.  Before the onset the data equal the
# twin's, so no false alarm is possible at 2 x the maximum.
name: default
seed: 2026
sample_time: 0.01
samples: 117230
profile: identification
ecu: {closed_loop: true, trim_limit: 0.25}
faults:
  - {kind: injector_clog, gamma: 0.7, onset: 585.0, ramp: 0}
injection: in_loop
noise: true
monitor:
  faults:
    - {name: bias, kind: output_bias, channel: afr}
    - {name: clog, kind: input_gain, channel: fpw}
  threshold: {h0_max_factor: 2.0}
expect:
  alarm: true
  no_alarm_before: onset
  detect_within: {seconds: 10}
  theta_hat: {clog: [0.7, 1.0]}
tags: [ci, default]
