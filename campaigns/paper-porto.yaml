# The paper's evaluation (Section 5.2) as a file, extended: what `./vtopa run`
# does with no arguments.  Copy it to make your own.
#
# Beside the paper's positions (VTOPA under the paper's model, RLTOPA, and
# 10 m left, right, front, back and up of VTOPA's), VTOPA with the airtime
# model and the served-throughput objective, with its own five offsets; and
# case A again at 0.1, 0.25, 0.5 and 0.75 of its demands (the load sweep);
# and in case C, where no single position serves UE4, the fewest UAVs that serve
# every UE (issue 11: each UAV an access point on its own channel).
# 2 runs of 3 s per position (the paper: 30 runs; its run length is not given)
# keep the whole campaign near 15 min on 2 idle cores; --runs 30 --duration 5 gives
# the paper's count and this project's earlier run length.
format: vtopa-campaign/1
name: paper-porto
description: >-
  Use cases A, B and C on the shipped Porto-like block: VTOPA's position under
  the paper's model, VTOPA with the airtime model (served-throughput), RLTOPA's,
  and 10 m left, right, front, back and up of each VTOPA position; case A also
  at 0.1-0.75 of its load; case C also with several UAVs (the fewest that serve
  every UE).
scenes: [../scenes/porto.json]
cases: [A, B, C]
load_scales: {A: [0.1, 0.25, 0.5, 0.75, 1.0]}
positions:
  - optimal
  - {name: vtopa-airtime, method: pso, model: airtime, objective: served-throughput}
  - rltopa
  - left
  - right
  - front
  - back
  - up
  - {name: airtime-left, from: vtopa-airtime, offset: [0, -10, 0]}
  - {name: airtime-right, from: vtopa-airtime, offset: [0, 10, 0]}
  - {name: airtime-front, from: vtopa-airtime, offset: [10, 0, 0]}
  - {name: airtime-back, from: vtopa-airtime, offset: [-10, 0, 0]}
  - {name: airtime-up, from: vtopa-airtime, offset: [0, 0, 10]}
  - {name: vtopa-multi, method: pso, uavs: auto, workloads: [C]}
offset_m: 10
optimizer: {method: pso, model: paper, objective: paper, seed: 0}
runs: 2
duration_s: 3.0
warmup_s: 1.0
timeout_s: 600
