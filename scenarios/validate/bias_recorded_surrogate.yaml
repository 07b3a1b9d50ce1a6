# The afr bias of Figs. 2-3 (recorded mode) on the surrogate plant: the baseline model identified
# on the NoFault engine run, simulated with Gaussian innovations of its covariance from the
# inputs recorded in that run, so the model is the truth and the chi-square theory holds
# exactly (`enginebench validate` checks W_U, the false-alarm rate and the detection times).
extends: ../paper/bias_recorded.yaml
name: bias_recorded_surrogate
plant: surrogate
expect: null
tags: [validate]
