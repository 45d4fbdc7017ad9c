# Every 2D row of the thesis (Table 4.1, sections 4.2.1-4.2.4, 4.4) on our own simulated flights,
# with the thesis's figures beside ours (shared/reference/thesis-results.md) and issue 5's targets.
# Run: tofslam study thesis-2d --out DIR [--jobs N] [--rows NAME,...] [--quick]
#
# Conditions as in the thesis: the built-in flights of thesis-a (and thesis-b for the second
# building), a noise-free IMU, and the thesis's own emulation: the zone reading is the mean of the
# dense-LIDAR points inside the zone's cone, clamped to the maximum distance (section 3.4.2),
# and the update-rate filter keeps a sweep when the sampling time has passed (section 3.4.1;
# 33 ms keeps every 30 Hz sweep). The SLAM runs with its defaults for the sensor family
# (dense / multizone / sparse): no per-row tuning. Variant with the physical sensor model and
# IMU noise: thesis-2d-physical.yaml.
name: thesis-2d
description: "Thesis 2D SLAM rows (Table 4.1, sections 4.2.1-4.2.4, 4.4): thesis emulation model, noise-free IMU"
seed: 0
quick_duration_s: 10.0
simulation:
  imu:
    noise: false          # the thesis added no sensor noise (section 3.3)
emulate:
  model: thesis           # zone reading = mean point of the zone's cone (section 3.4.2)
  timing: thesis          # update-rate filter on the dense sweeps (section 3.4.1)
  source: recording       # from the dense LIDAR rays, as the thesis filtered its bag
rows:
  # --- 4.2.1: effects of LIDAR resolution, 13 sensors, every 30 Hz sweep, 4 m -----------------
  - name: a-dense
    label: dense LIDAR pair (unfiltered)
    world: thesis-a
    dense: true
    thesis: {rms_x_cm: 6.3, rms_y_cm: 6.5, cumulated_rms_cm: 12.8, source: "Table 4.1, section 4.2.1.1"}
  - name: a-13-4x4-30hz-4m
    label: 13 sensors, 4x4, 30 Hz, 4 m
    world: thesis-a
    layout: "ring:13"
    mode: 4x4-33ms-long
    cycle_ms: 33.0
    max_range_m: 4.0
    thesis: {rms_x_cm: 8.12, rms_y_cm: 10.48, cumulated_rms_cm: 18.6, source: "Table 4.1, section 4.2.1.2"}
  - name: a-13-3x3-30hz-4m
    label: 13 sensors, 3x3, 30 Hz, 4 m
    world: thesis-a
    layout: "ring:13"
    mode: 3x3-33ms-long
    cycle_ms: 33.0
    max_range_m: 4.0
    thesis:
      rms_x_cm: 4.04
      rms_y_cm: 7.3
      cumulated_rms_cm: 11.34
      source: "section 4.2.1.3 (Table 4.1)"
      note: "Table 4.1 prints 15.74 cm cumulated and 11.34 cm on y; the text's 4.04 + 7.3 = 11.34 cm is used"
  - name: a-13-2x2-30hz-4m
    label: 13 sensors, 2x2, 30 Hz, 4 m
    world: thesis-a
    layout: "ring:13"
    mode: 2x2-33ms-long
    cycle_ms: 33.0
    max_range_m: 4.0
    thesis:
      rms_x_cm: 7.95
      rms_y_cm: 14.17
      cumulated_rms_cm: 22.13
      source: "Table 4.1, section 4.2.1.4"
      note: "15 cm grid; on a 5 cm grid 43.4 cm with a 1.4 m peak"
  - name: a-13-1x1-30hz-4m
    label: 13 sensors, 1x1, 30 Hz, 4 m
    world: thesis-a
    layout: "ring:13"
    mode: 1x1-33ms-long
    cycle_ms: 33.0
    max_range_m: 4.0
    thesis: {outcome: failed, source: "Table 4.1, section 4.2.1.5", note: "could not be tuned: unstable and unreliable"}
  # --- 4.2.2: realistic sampling rate, 13 sensors, 4 m ----------------------------------------
  - name: a-13-4x4-400ms-4m
    label: 13 sensors, 4x4, 400 ms, 4 m
    world: thesis-a
    layout: "ring:13"
    mode: 4x4-33ms-long
    cycle_ms: 400.0
    max_range_m: 4.0
    thesis: {cumulated_rms_cm: 16.49, source: "section 4.2.2.1", note: "5 cm grid; 18.95 cm on a 15 cm grid"}
  - name: a-13-3x3-220ms-4m
    label: 13 sensors, 3x3, 220 ms, 4 m
    world: thesis-a
    layout: "ring:13"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 4.0
    thesis: {rms_x_cm: 6.4, rms_y_cm: 8.2, cumulated_rms_cm: 14.67, source: "section 4.2.2.2", note: "15 cm grid"}
  # --- 4.2.3: maximum distance 2.75 m (what the sensor reports at a true 3 m), 13 sensors --------
  - name: a-13-4x4-400ms-2.75m
    label: 13 sensors, 4x4, 400 ms, 2.75 m
    world: thesis-a
    layout: "ring:13"
    mode: 4x4-33ms-long
    cycle_ms: 400.0
    max_range_m: 2.75
    thesis: {cumulated_rms_cm: 49.6, source: "section 4.2.3", note: "failed in the big room"}
  - name: a-13-3x3-220ms-2.75m
    label: 13 sensors, 3x3, 220 ms, 2.75 m
    world: thesis-a
    layout: "ring:13"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 2.75
    thesis: {cumulated_rms_cm: 45.0, source: "section 4.2.3", note: "constant y offset from a shortened corridor"}
  # --- 4.2.4: reduced sets of evenly distributed sensors ---------------------------------------
  - name: a-8-4x4-400ms-2.75m
    label: 8 sensors, 4x4, 400 ms, 2.75 m
    world: thesis-a
    layout: "ring:8"
    mode: 4x4-33ms-long
    cycle_ms: 400.0
    max_range_m: 2.75
    thesis: {cumulated_rms_cm: 34.1, source: "section 4.2.4"}
  - name: a-8-3x3-220ms-2.75m
    label: 8 sensors, 3x3, 220 ms, 2.75 m
    world: thesis-a
    layout: "ring:8"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 2.75
    thesis: {cumulated_rms_cm: 89.5, source: "section 4.2.4", note: "failed to track in the big room"}
  - name: a-7-4x4-400ms-2.75m
    label: 7 sensors, 4x4, 400 ms, 2.75 m
    world: thesis-a
    layout: "ring:7"
    mode: 4x4-33ms-long
    cycle_ms: 400.0
    max_range_m: 2.75
    thesis: {outcome: failed, source: "section 4.2.4", note: "same result as 6 sensors: no parameters made mapping work"}
  - name: a-7-3x3-220ms-2.75m
    label: 7 sensors, 3x3, 220 ms, 2.75 m
    world: thesis-a
    layout: "ring:7"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 2.75
    thesis: {outcome: failed, source: "section 4.2.4", note: "same result as 6 sensors: no parameters made mapping work"}
  - name: a-6-4x4-400ms-2.75m
    label: 6 sensors, 4x4, 400 ms, 2.75 m
    world: thesis-a
    layout: "ring:6"
    mode: 4x4-33ms-long
    cycle_ms: 400.0
    max_range_m: 2.75
    thesis: {outcome: failed, source: "section 4.2.4, figure 4.33", note: "no combination of parameters mapped reliably"}
  - name: a-6-3x3-220ms-2.75m
    label: 6 sensors, 3x3, 220 ms, 2.75 m
    world: thesis-a
    layout: "ring:6"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 2.75
    thesis: {outcome: failed, source: "section 4.2.4", note: "similar failed maps as with 4x4"}
  - name: a-6-4x4-400ms-4m
    label: 6 sensors, 4x4, 400 ms, 4 m
    world: thesis-a
    layout: "ring:6"
    mode: 4x4-33ms-long
    cycle_ms: 400.0
    max_range_m: 4.0
    thesis: {cumulated_rms_cm: 37.32, source: "section 4.2.4, figure 4.32", note: "tuning difficult, sensitive to small weight changes"}
  # --- 4.4: the second building ----------------------------------------------------------------
  - name: b-8-3x3-220ms-2.75m
    label: second building, 8 sensors, 3x3, 220 ms, 2.75 m
    world: thesis-b
    layout: "ring:8"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 2.75
    thesis: {outcome: lost, source: "section 4.4, figure 4.50", note: "lost track in the big open room: a slip of about 3 m"}
targets:
  # Issue 5, "Targets".
  - name: every row at most half the thesis's cumulated RMS
    rows: all
    max_ratio_to_thesis: 0.5
  - name: realistic 8-sensor 3x3 220 ms 2.75 m row at 10 cm or less
    rows: [a-8-3x3-220ms-2.75m]
    max_cumulated_rms_cm: 10.0
  - name: rows the thesis could not do (1x1; 6 and 7 sensors at 2.75 m) tracked with 30 cm or less
    rows: [a-13-1x1-30hz-4m, a-7-4x4-400ms-2.75m, a-7-3x3-220ms-2.75m, a-6-4x4-400ms-2.75m, a-6-3x3-220ms-2.75m]
    not_lost: true
    max_cumulated_rms_cm: 30.0
  - name: thesis-b's big open room tracked without a slip over 0.5 m
    rows: [b-8-3x3-220ms-2.75m]
    not_lost: true
    max_error_m: 0.5
