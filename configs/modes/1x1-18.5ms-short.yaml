# VL53L1X operating mode 1x1-18.5ms-short (tofslam.sensors.modes preset).
# Figures: cycle 17.9 ms, reach 2.00 m, limit 2.00 m (measured: cycle_ms, reach_m).
# Leave cycle_ms / reach_m / limit_m out to use the measured figures (presets) or the rules.
name: 1x1-18.5ms-short
distance_preset: short
timing_budget_ms: 18.5
zoning: 1
section: 4.1.3
note: 56 Hz in single-shot mode; to 2 m with 7 mm std; 0 (no target) beyond 2 m
