# Fig. 4: the score statistic W_U of the injector clog (input_gain on fpw: gamma fpw and
# (gamma fpw)^2 in the basis, Table II) on the NoFault data, 500-sample start-up.
#
# Measured: maximum 25.1 (the paper: 63); 27 alarm episodes over the chi-square(1) 1 % level 6.63
# (mismodelling).  Seeds 1-8: maximum 4.6-25.1.
#
# Where the engine differs: I_s(gamma) = 122 per sample (the paper: 1.3), so a clog is 94 x easier
# to see than in the paper, the opposite of the bias (nofault_bias.yaml): fpw acts on the afr
# through the model's input part, while a constant afr offset is absorbed by its noise model.
extends: nominal.yaml
name: nofault_clog
monitor:
  faults: [{name: clog, kind: input_gain, channel: fpw}]
  burn_in: 500
expect:
  alarm: true          # at the chi-square level: mismodelling
  h0_max_below: 30     # measured 25.1; the paper's 63
tags: [ci, paper]
