# The unseen-building check: office-c (benchmarks/worlds/office-c.yaml, a 24 m x 2 m corridor with
# eight rooms of 6-8 m, most wider than the 2.75 m reach) flown by benchmarks/worlds/office-c.csv,
# which visits every room. Nothing in the SLAM defaults was chosen on this building; run it at
# several seeds (--seed changes the flight's disturbances, the IMU noise and the range noise) to
# see how robust a change is beyond thesis-a and thesis-b.
# Run: tofslam study benchmarks/studies/office-c.yaml --out DIR [--seed N]
name: office-c
description: "Unseen building: office-c corridor and rooms, physical VL53L1X model, noisy IMU"
seed: 0
quick_duration_s: 10.0
simulation:
  mission: ../worlds/office-c.csv
  imu:
    noise: true
emulate:
  model: physical
  timing: zones
  source: auto
rows:
  - {name: c-dense, label: "dense LIDAR pair", world: ../worlds/office-c.yaml, dense: true}
  - {name: c-13-4x4-400ms-2.75m, label: "13 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/office-c.yaml,
     layout: "ring:13", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
  - {name: c-8-4x4-400ms-2.75m, label: "8 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/office-c.yaml,
     layout: "ring:8", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
  - {name: c-8-3x3-220ms-2.75m, label: "8 sensors, 3x3, 220 ms, 2.75 m", world: ../worlds/office-c.yaml,
     layout: "ring:8", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: c-7-3x3-220ms-2.75m, label: "7 sensors, 3x3, 220 ms, 2.75 m", world: ../worlds/office-c.yaml,
     layout: "ring:7", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: c-6-4x4-400ms-2.75m, label: "6 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/office-c.yaml,
     layout: "ring:6", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
targets:
  - name: tracked everywhere in a building nothing was tuned on
    rows: all
    not_lost: true
