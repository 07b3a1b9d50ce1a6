# The injector clog of Figs. 4-5 (recorded mode, gamma 0.7) on the surrogate plant.  The model is
# the truth, but the quadratic basis has (gamma fpw)^2 terms, so the log-likelihood is not
# quadratic in gamma: the slope of W_U is not delta_s = (1 - gamma)^2 I_s (eq. 19, a first-order
# expansion at gamma = 1) and W_U under the fault is not exactly ncx2(d, N delta_s); H0 is exact.
extends: ../paper/clog_recorded.yaml
name: clog_recorded_surrogate
plant: surrogate
expect: null
tags: [validate]
