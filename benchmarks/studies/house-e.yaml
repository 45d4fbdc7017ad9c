# A held-out building: house-e (benchmarks/worlds/house-e.yaml, a 1.4 m hallway, four rooms within
# the reach from their middle and a 4 m x 10 m living room) flown by benchmarks/worlds/house-e.csv,
# which visits every room. Made at stop 38, after every SLAM default was set: nothing was chosen
# on this building. Physical VL53L1X model and noisy IMU, as in office-c; the rows are the multizone
# layouts the thesis ran, the 13 x 2x2 sparse row and the four-sensor ring of few-sensors.
# Run: tofslam study benchmarks/studies/house-e.yaml --out DIR [--seeds 0-2]
name: house-e
description: "Unseen building: house-e hallway, four rooms and a living room, physical VL53L1X model, noisy IMU"
seed: 0
quick_duration_s: 10.0
simulation:
  mission: ../worlds/house-e.csv
  imu:
    noise: true
emulate:
  model: physical
  timing: zones
  source: auto
rows:
  - {name: e-dense, label: "dense LIDAR pair", world: ../worlds/house-e.yaml, dense: true}
  - {name: e-8-4x4-400ms-2.75m, label: "8 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/house-e.yaml,
     layout: "ring:8", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
  - {name: e-8-3x3-220ms-2.75m, label: "8 sensors, 3x3, 220 ms, 2.75 m", world: ../worlds/house-e.yaml,
     layout: "ring:8", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: e-7-3x3-220ms-2.75m, label: "7 sensors, 3x3, 220 ms, 2.75 m", world: ../worlds/house-e.yaml,
     layout: "ring:7", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: e-6-4x4-400ms-2.75m, label: "6 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/house-e.yaml,
     layout: "ring:6", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
  - {name: e-4-3x3-220ms-2.75m, label: "4 sensors, 3x3, 220 ms, 2.75 m", world: ../worlds/house-e.yaml,
     layout: "ring:4", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: e-13-2x2-30hz-4m, label: "13 sensors, 2x2, 30 Hz, 4 m", world: ../worlds/house-e.yaml,
     layout: "ring:13", mode: 2x2-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
targets:
  - name: tracked everywhere in a building nothing was tuned on
    rows: all
    not_lost: true
