# tofslam sensor layout. Frames tof_NN follow the sensor order; angles in degrees (REP 103:
# positive pitch tilts the optical axis down), positions in metres in base_link.
name: ring-6
description: 'thesis reduced 2D layout (section 4.2.4): 6 sensors evenly on the horizontal plane'
mode: 4x4-33ms-long
body: {radius_m: 0.3, z_min_m: -0.15, z_max_m: 0.15}
sensors:
- name: ring_00
  position_m: [0.05, 0.0, 0.0]
  yaw_deg: 0.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_01
  position_m: [0.025, 0.043301, 0.0]
  yaw_deg: 60.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_02
  position_m: [-0.025, 0.043301, 0.0]
  yaw_deg: 120.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_03
  position_m: [-0.05, 0.0, 0.0]
  yaw_deg: 180.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_04
  position_m: [-0.025, -0.043301, 0.0]
  yaw_deg: -120.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_05
  position_m: [0.025, -0.043301, 0.0]
  yaw_deg: -60.0
  pitch_deg: 0.0
  roll_deg: 0.0
