# A sweep in one file: two MCS mixes x four UAV positions (VTOPA's, the UEs'
# centroid, and VTOPA's 20 m and 40 m higher) x 10 runs.
format: vtopa-campaign/1
name: sweep-mcs-height
scenes: [../scenes/porto.json]
mcs:
  - [0, 0, 0, 0, 0, 0, 0, 0]
  - [2, 2, 2, 2, 1, 1, 1, 1]
positions:
  - optimal
  - centroid
  - {name: plus20m, from: optimal, offset: [0, 0, 20]}
  - {name: plus40m, from: optimal, offset: [0, 0, 40]}
runs: 10
duration_s: 3.0
warmup_s: 1.0
