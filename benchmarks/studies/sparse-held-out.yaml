# Held-out checks of the sparse family: a 10-sensor ring on thesis-a and 13 x 1x1 / 2x2 in
# thesis-b, neither flown by the built-in studies; thesis-2d-physical's flight, model and IMU noise.
base: thesis-2d-physical
name: sparse-held-out
rows:
  - {name: a-10-2x2-30hz-4m, label: "10 sensors, 2x2, 30 Hz, 4 m", world: thesis-a, layout: "ring:10", mode: 2x2-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
  - {name: a-10-1x1-30hz-4m, label: "10 sensors, 1x1, 30 Hz, 4 m", world: thesis-a, layout: "ring:10", mode: 1x1-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
  - {name: b-13-1x1-30hz-4m, label: "13 sensors, 1x1, 30 Hz, 4 m", world: thesis-b, layout: "ring:13", mode: 1x1-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
  - {name: b-13-2x2-30hz-4m, label: "13 sensors, 2x2, 30 Hz, 4 m", world: thesis-b, layout: "ring:13", mode: 2x2-33ms-long, cycle_ms: 33.0, max_range_m: 4.0}
targets:
  - name: tracked on a layout and in a building nothing was tuned on
    rows: all
    not_lost: true
