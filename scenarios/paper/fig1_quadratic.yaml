# The paper's Fig. 1 for the quadratic basis: the state order AIC chooses on the NoFault data, with the
# delays removed (delays: auto, the paper's procedure) and without (delays: none).  The paper, with
# the quadratic basis: 7 states with the delays removed, 16 without.  The engine (seed 2026,
# measured with this file): linear 14 / 13, quadratic 21 / 21, cubic 23 / 22 states (auto / none),
# and the curve without delays removed lies lower, not higher (quadratic minimum AIC -434,466
# without against -434,166 with).  The reason is the fuel path: the delay tests find fpw and maf
# at 1 sample (the expectation below says so) while the physical fuel-to-UEGO transport delay varies
# from 5 to 34 samples with rpm and flow (fmus/MODEL.md §1.7), which a fixed-delay model cannot
# remove; the delays that are found (TPS 6, map 2, and 20 = "no effect found" on SA, VIgnition and
# rpm) do not lower the order.  The AIC curves are in each run's summary.json
# (measurement.identification.criterion_curve); benchmarks/engine_aic_curves.py plots them.
extends: nominal.yaml
name: fig1_quadratic
identify: {basis: quadratic}
sweep:
  identify.delays: [auto, none]
expect:
  order: [21, 21]
  delays: {fpw: [1, 1], maf: [1, 1]}
tags: [paper, fig1]
