# thesis-2d with the physical VL53L1X model and IMU noise on (issue 5: "With the physical sensor
# model and IMU noise on, still tracked everywhere above"). Same rows and thesis figures as
# thesis-2d.yaml; only what differs is given here.
#
# Physical model: each zone reports a range on its axis with the measured noise, reach and bias
# of its operating mode and a VL53L1X range status (tofslam.sensors.modes); zones are read one
# after another within the read-out cycle, each from the drone's pose at its own time; the rays
# are cast on the world mesh (finer than the dense LIDAR's 1.4 x 2.8 degree pattern).
# The IMU carries the simulator's default MEMS noise model (white noise, bias walk, turn-on bias).
base: thesis-2d
name: thesis-2d-physical
description: "Thesis 2D SLAM rows with the physical VL53L1X model (per-zone timing) and a noisy IMU"
simulation:
  imu:
    noise: true
emulate:
  model: physical
  timing: zones
  source: auto
targets:
  - name: with the physical sensor model and IMU noise on, still tracked everywhere
    rows: all
    not_lost: true
