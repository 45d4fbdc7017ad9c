# A second unseen-building check: warehouse-d (benchmarks/worlds/warehouse-d.yaml, two 13 m shelf
# rows making 3 m and 2.5 m aisles, a 6.5 m open area with pillars, an office) flown by
# benchmarks/worlds/warehouse-d.csv. Made after the multizone closures were shaped by their
# weak direction (measured on office-c), so that that change is checked on a building it was not
# measured on either. The same rows as office-c's study.
# Run: tofslam study benchmarks/studies/warehouse-d.yaml --out DIR [--seeds 0-2]
name: warehouse-d
description: "Unseen building: warehouse-d aisles, open area and office, physical VL53L1X model, noisy IMU"
seed: 0
quick_duration_s: 10.0
simulation:
  mission: ../worlds/warehouse-d.csv
  imu:
    noise: true
emulate:
  model: physical
  timing: zones
  source: auto
rows:
  - {name: d-dense, label: "dense LIDAR pair", world: ../worlds/warehouse-d.yaml, dense: true}
  - {name: d-13-4x4-400ms-2.75m, label: "13 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/warehouse-d.yaml,
     layout: "ring:13", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
  - {name: d-8-4x4-400ms-2.75m, label: "8 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/warehouse-d.yaml,
     layout: "ring:8", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
  - {name: d-8-3x3-220ms-2.75m, label: "8 sensors, 3x3, 220 ms, 2.75 m", world: ../worlds/warehouse-d.yaml,
     layout: "ring:8", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: d-7-3x3-220ms-2.75m, label: "7 sensors, 3x3, 220 ms, 2.75 m", world: ../worlds/warehouse-d.yaml,
     layout: "ring:7", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: d-6-4x4-400ms-2.75m, label: "6 sensors, 4x4, 400 ms, 2.75 m", world: ../worlds/warehouse-d.yaml,
     layout: "ring:6", mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
targets:
  - name: tracked everywhere in a building nothing was tuned on
    rows: all
    not_lost: true
