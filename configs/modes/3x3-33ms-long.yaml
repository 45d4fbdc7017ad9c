# VL53L1X operating mode 3x3-33ms-long (tofslam.sensors.modes preset).
# Figures: cycle 220.0 ms, reach 2.50 m, limit 4.00 m (measured: cycle_ms, reach_m).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 3x3-33ms-long
distance_preset: long
timing_budget_ms: 33.0
zoning: 3
section: 4.1.2, 4.2.2, 4.2.4
note: scan 220 ms; reliable to 2.5 m; about 25 cm short at 3 m
