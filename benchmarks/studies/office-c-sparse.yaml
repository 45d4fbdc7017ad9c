name: office-c-sparse
description: "Unseen building: office-c with the sparse rows (13 x 1x1 and 13 x 2x2, 30 Hz, 4 m), physical VL53L1X model, noisy IMU"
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
  - {name: c-13-2x2-30hz-4m, label: "13 sensors, 2x2, 30 Hz, 4 m", world: ../worlds/office-c.yaml,
     layout: "ring:13", mode: 2x2-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
  - {name: c-13-1x1-30hz-4m, label: "13 sensors, 1x1, 30 Hz, 4 m", world: ../worlds/office-c.yaml,
     layout: "ring:13", mode: 1x1-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
targets:
  - name: tracked everywhere in a building nothing was tuned on
    rows: all
    not_lost: true
