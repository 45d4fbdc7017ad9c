# VL53L1X operating mode 4x4-18.5ms-short (tofslam.sensors.modes preset).
# Figures: cycle 265.0 ms, reach 1.00 m, limit 1.00 m (measured: cycle_ms, reach_m).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 4x4-18.5ms-short
distance_preset: short
timing_budget_ms: 18.5
zoning: 4
section: 4.1.3
note: scan 265 ms with about 1 m reach
