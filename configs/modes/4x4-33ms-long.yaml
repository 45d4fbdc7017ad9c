# VL53L1X operating mode 4x4-33ms-long (tofslam.sensors.modes preset).
# Figures: cycle 390.0 ms, reach 2.50 m, limit 4.00 m (measured: cycle_ms, reach_m).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 4x4-33ms-long
distance_preset: long
timing_budget_ms: 33.0
zoning: 4
section: 4.1.2, 4.1.3, 4.2.4
note: scan 390 ms (filter used 400 ms); reliable to 2.5 m; reports 2.75 m at a true 3 m
