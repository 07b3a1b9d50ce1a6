# Fig. 1, quadratic basis, on the scheduled baseline (#11): fig1_quadratic.yaml with the delay
# schedule v(t) = c1 120/rpm + c2 / maf on every input (as nofault_bias_cross_scheduled.yaml, there
# with the cross basis).  The variable transport delay modelled, the AIC order is 10 with the delay
# tests after the schedule and 11 with no constant delay removed, against 21 and 21 without the
# schedule: 10 / 21 = 0.48, the paper's 7 / 16 = 0.44.  The delays left after the schedule: fpw 1,
# maf 1 (the model reads them 1 + v(t) samples back, v = 5-33 samples).
extends: fig1_quadratic.yaml
name: fig1_quadratic_scheduled
identify:
  delay_schedule: {inputs: all, features: [120/rpm, 1/maf]}
sweep:
  identify.delays: [auto, none]
expect:
  order: [10, 11]
  delays: {fpw: [1, 1], maf: [1, 1]}
tags: [paper, fig1, schedule]
