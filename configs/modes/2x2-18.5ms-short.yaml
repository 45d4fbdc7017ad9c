# VL53L1X operating mode 2x2-18.5ms-short (tofslam.sensors.modes preset).
# Figures: cycle 66.6 ms, reach 1.41 m, limit 1.41 m (all by rule).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 2x2-18.5ms-short
distance_preset: short
timing_budget_ms: 18.5
zoning: 2
section: ''
note: figures by rule (not measured)
