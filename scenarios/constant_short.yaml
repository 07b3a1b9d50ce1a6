# A short steady point (30 s at 2000 rpm, 12 % TPS), noise off: a quick smoke test of the bench.
name: constant_short
seed: 1
sample_time: 0.01
duration: 30
profile:
  kind: constant
  operating_point: {rpm: 2000, TPS: 12}
ecu: {closed_loop: true, trim_limit: 0.25}
noise: false
