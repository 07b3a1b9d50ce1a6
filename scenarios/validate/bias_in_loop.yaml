# The paper's afr sensor bias (0.2 AFR from t = 0) injected in the loop on the engine: the ECU
# reads the biased afr and trims the fuel to hold it at the target, so the engine's true afr
# moves by about -0.2 and the measured one returns to the target after the loop's response: the
# shift the monitor sees is not the recorded-mode dtheta = 0.2 of the theory.  Compare with
# scenarios/paper/bias_recorded.yaml (the fault added to the NoFault record).
extends: ../paper/bias_recorded.yaml
name: bias_in_loop
injection: in_loop
expect: null
tags: [validate]
