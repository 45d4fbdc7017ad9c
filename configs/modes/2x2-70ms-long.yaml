# VL53L1X operating mode 2x2-70ms-long (tofslam.sensors.modes preset).
# Figures: cycle 176.8 ms, reach 3.00 m, limit 4.00 m (measured: reach_m).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 2x2-70ms-long
distance_preset: long
timing_budget_ms: 70.0
zoning: 2
section: 4.1.2
note: accurate at 3 m, 16 cm off at 3.5 m
