# Held-out layouts with fewer sensors than any thesis row: four and five VL53L1X on thesis-a, and
# the Crazyflie Multi-ranger deck's four horizontal single-zone sensors (configs/layouts/
# multiranger.yaml, its up sensor sees only the ceiling); thesis-2d-physical's flight, model and
# IMU noise. Made after the SLAM defaults were set: nothing was tuned on these layouts.
# Run: tofslam study benchmarks/studies/few-sensors.yaml --out DIR --seeds 0-2
base: thesis-2d-physical
name: few-sensors
description: "Held-out layouts: four and five sensors on thesis-a, physical VL53L1X model, noisy IMU"
rows:
  - {name: a-multiranger-1x1-30hz-4m, label: "Multi-ranger deck (4 x 1x1 + up), 30 Hz, 4 m", world: thesis-a,
     layout: ../../configs/layouts/multiranger.yaml, mode: 1x1-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
  - {name: a-4-4x4-400ms-2.75m, label: "4 sensors, 4x4, 400 ms, 2.75 m", world: thesis-a, layout: "ring:4",
     mode: 4x4-33ms-long, cycle_ms: 400.0, max_range_m: 2.75}
  - {name: a-4-3x3-220ms-2.75m, label: "4 sensors, 3x3, 220 ms, 2.75 m", world: thesis-a, layout: "ring:4",
     mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
  - {name: a-5-3x3-220ms-2.75m, label: "5 sensors, 3x3, 220 ms, 2.75 m", world: thesis-a, layout: "ring:5",
     mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
targets:
  - name: tracked with fewer sensors than the thesis's six
    rows: all
    not_lost: true
