# §VIII, NoFault: the joint statistic of the bias and the clog (2 d.f.) on the NoFault data,
# 500-sample start-up; the base of both_recorded.yaml and the isolation files.
#
# Measured: maximum 30.8; 29 alarm episodes over the chi-square(2) 1 % level 9.21 (mismodelling).
# Seeds 1-8: 14.7-53.7.
#
# Where the engine differs: the paper finds the two tests independent (the cross partial of the
# LLF in Table II is zero).  On the engine the information matrix is [[0.736, -9.30],
# [-9.30, 122]]: score correlation -0.981.  Both faults raise the afr reading (a bias b > 0 on the
# sensor, a clog gamma < 1 as a lean mixture), so their scores nearly oppose each other, and the
# projected tests that isolate them (§VIII) have 1 - 0.981^2 = 3.8 % of the information left
# (isolation_bias.yaml, isolation_clog.yaml).
extends: nominal.yaml
name: nofault_both
monitor:
  faults:
    - {name: bias, kind: output_bias, channel: afr}
    - {name: clog, kind: input_gain, channel: fpw}
  burn_in: 500
expect:
  alarm: true          # at the chi-square level: mismodelling
  h0_max_below: 35     # measured 30.8
tags: [ci, paper]
