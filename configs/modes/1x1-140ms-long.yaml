# VL53L1X operating mode 1x1-140ms-long (tofslam.sensors.modes preset).
# Figures: cycle 81.7 ms, reach 4.00 m, limit 4.00 m (measured: reach_m).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 1x1-140ms-long
distance_preset: long
timing_budget_ms: 140.0
zoning: 1
section: 4.1.2
note: ranges farthest (4 m) with 9 mm standard deviation
