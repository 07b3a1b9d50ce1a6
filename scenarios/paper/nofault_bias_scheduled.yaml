# Fig. 2 on the scheduled baseline (#11): nofault_bias.yaml with the transport delay of every input
# modelled as a delay schedule v(t) = c1 120/rpm + c2 / maf samples (the ECU's transport-delay table;
# README "Scheduled delays"), estimated by maximum likelihood: c1 = 123.2 +- 0.5, c2 = 71.3 +- 1.0.
# The model reads each input 1 + v(t) samples back, against the engine's own transport delay 1.12
# samples late on average (s.d. 0.55; 97 % within 2 samples), and its AIC order is 10 instead of 21
# (benchmarks/engine_delay_schedule.out.txt).
#
# Measured here: NoFault maximum of the bias test 5.0 (the fixed-delay baseline: 19.6; the paper: 23),
# below the chi-square(1) 1 % level 6.63, so on this seed the chi-square threshold no longer alarms
# on fault-free data.  Seeds 1-6: 3.2, 9.7, 5.4, 6.8, 14.2, 9.4 (the fixed-delay baseline: 3.9, 5.8,
# 4.6, 21.6, 10.4, 10.2): lower on four of six, and over 6.63 on four of six: the mismodelling is
# smaller, not gone.  I_s(b) = 0.59 per AFR^2 (fixed delays: 0.74): the schedule does not bring the
# paper's 100 (the ratio air/fuel is formed before the delay; benchmarks/engine_error_budget.py).
extends: nofault_bias.yaml
name: nofault_bias_scheduled
identify:
  delay_schedule: {inputs: all, features: [120/rpm, 1/maf]}
expect:
  alarm: false
  h0_max_below: 10
tags: [ci, paper, schedule]
