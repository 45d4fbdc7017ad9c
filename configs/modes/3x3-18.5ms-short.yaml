# VL53L1X operating mode 3x3-18.5ms-short (tofslam.sensors.modes preset).
# Figures: cycle 149.7 ms, reach 1.15 m, limit 1.15 m (all by rule).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 3x3-18.5ms-short
distance_preset: short
timing_budget_ms: 18.5
zoning: 3
section: ''
note: figures by rule (not measured)
