# VL53L1X operating mode 1x1-33ms-long (tofslam.sensors.modes preset).
# Figures: cycle 24.4 ms, reach 3.36 m, limit 4.00 m (all by rule).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 1x1-33ms-long
distance_preset: long
timing_budget_ms: 33.0
zoning: 1
section: ''
note: figures by rule (not measured)
