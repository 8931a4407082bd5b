# The paper's evaluation (Section 5.2) as a file: what `./vtopa run` does with
# no arguments.  Copy it to make your own.
format: vtopa-campaign/1
name: paper-porto
description: >-
  Use cases A, B and C on the shipped Porto-like block: 30 runs at VTOPA's
  position, at RLTOPA's (the paper's RL baseline) and 10 m left, right,
  front, back and up of VTOPA's.
scenes: [../scenes/porto.json]
cases: [A, B, C]
positions: [optimal, rltopa, left, right, front, back, up]
offset_m: 10
optimizer: {method: pso, model: paper, seed: 0}
runs: 30
duration_s: 5.0
warmup_s: 1.0
timeout_s: 600
