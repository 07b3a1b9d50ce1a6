# +20 % fuel step at 10 s in closed loop (fmus/MODEL.md §5.9), noise off.
name: fuel_step_short
seed: 1
sample_time: 0.01
duration: 40
profile:
  kind: steps
  steps:
    - {time: 0, rpm: 2000, TPS: 12}
    - {time: 10, fuel_multiplier: 1.2}
noise: false
