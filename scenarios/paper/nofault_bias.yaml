# Fig. 2: the score statistic W_U of the afr bias (output_bias on afr, 1 d.f.) on the NoFault data.
# The start-up is fixed at 500 samples for every paper/ file (the model's own is 402: its delay
# blocks plus the decay of Phi - K H to 1e-6; the paper's 29 leaves the zero-state start in the
# statistic: maximum 124 instead of 19.6, `benchmarks/engine_monitoring_replication.py --burn-in 29`).
#
# Measured: maximum 19.6 (the paper: 23); 13 alarm episodes over the chi-square(1) 1 % level 6.63,
# so a chi-square threshold alarms on fault-free data: the model is mismodelled, as in the paper
# ("Clearly, there is significant mismodeling").  Over seeds 1-8 the maximum is 3.9-21.6: this seed
# is at the high end.
#
# Where the engine differs: the information per sample of a constant afr bias is
# I_s(b) = 0.736 per AFR^2, not the paper's 100.  I_s = g^2 / R with g the DC gain of the
# innovations filter y -> nu: R = 0.00143 (innovation s.d. 0.038 AFR) and g = 0.0325 here; the
# paper's 100 is R ~ 0.01 with g ~ 1.  The identified noise model has a slow root (|eig(Phi - K H)|
# 0.9645) that absorbs 97 % of any constant afr offset (benchmarks/engine_investigation.out.txt), so
# a bias is 136 x harder to see than in the paper (bias_recorded.yaml).  Seeds 1-8: 0.47-0.90.
extends: nominal.yaml
name: nofault_bias
monitor:
  faults: [{name: bias, kind: output_bias, channel: afr}]
  burn_in: 500
expect:
  alarm: true          # at the chi-square level: mismodelling, not a fault
  h0_max_below: 23     # the paper's NoFault maximum; measured 19.6
tags: [ci, paper]
