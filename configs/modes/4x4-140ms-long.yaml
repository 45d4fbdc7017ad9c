# VL53L1X operating mode 4x4-140ms-long (tofslam.sensors.modes preset).
# Figures: cycle 1306.8 ms, reach 2.86 m, limit 4.00 m (all by rule).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 4x4-140ms-long
distance_preset: long
timing_budget_ms: 140.0
zoning: 4
section: ''
note: figures by rule (not measured)
