# Diagnostic: warehouse-d's study (benchmarks/studies/warehouse-d.yaml) flown without the
# simulator's wind (simulation.disturbances.wind_std_mps 0; the default is 0.15 m/s with a 2 s
# time constant), everything else the same. Along a shelf aisle the scans leave its length open
# and the navigator's velocity rests on the rotor drag, which reads the airspeed: this separates
# what the wind costs there from what the navigator and the matcher cost on their own.
# Run: tofslam study benchmarks/studies/warehouse-d-still-air.yaml --out DIR [--seeds 0-2]
base: warehouse-d.yaml
name: warehouse-d-still-air
description: "Unseen building: warehouse-d without wind, physical VL53L1X model, noisy IMU"
simulation:
  disturbances:
    wind_std_mps: 0.0
