# Diagnostic: thesis-2d's thesis-b row (8 sensors, 3x3, 220 ms, 2.75 m) flown without the
# simulator's wind (simulation.disturbances.wind_std_mps 0; the default is 0.15 m/s with a 2 s
# time constant), everything else as in `tofslam study thesis-2d`. In thesis-b's open room the
# scans hold a handful of hits and the navigator's only velocity check is the rotor drag, which
# sees the airspeed: an unobserved wind then becomes a ground-velocity error. Compare its row
# with thesis-2d's to see how much of the room's slip the wind makes.
# Run: tofslam study benchmarks/studies/thesis-b-still-air.yaml --out DIR [--seed N]
name: thesis-b-still-air
description: "thesis-b 8 x 3x3 220 ms 2.75 m without wind (thesis emulation, noise-free IMU)"
seed: 0
quick_duration_s: 10.0
simulation:
  imu:
    noise: false
  disturbances:
    wind_std_mps: 0.0
emulate:
  model: thesis
  timing: thesis
  source: recording
rows:
  - {name: b-8-3x3-220ms-2.75m, label: "second building, 8 sensors, 3x3, 220 ms, 2.75 m, still air", world: thesis-b,
     layout: "ring:8", mode: 3x3-33ms-long, cycle_ms: 220.0, max_range_m: 2.75}
targets:
  - name: thesis-b's big open room tracked without a slip over 0.5 m
    rows: all
    not_lost: true
    max_error_m: 0.5
