# Checking settings: no disturbances, noise-free IMU at 1 kHz (integrates back to the ground
# truth), everything else as default.yaml. Only the keys that differ from the defaults.
disturbances:
  enabled: false
imu:
  noise: false
  rate_hz: 1000.0
