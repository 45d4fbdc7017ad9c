# Faster than the thesis: speed limit 3 m/s (the highest the planner accepts), 2 m/s^2, yaw
# 90 deg/s. Indoors the turns and the acceleration limit bind first: the thesis-a mission then
# peaks near 1.9 m/s and takes about 132 s instead of 144 s.
planner:
  max_speed_mps: 3.0
  max_accel_mps2: 2.0
  max_yaw_rate_deg_s: 90.0
