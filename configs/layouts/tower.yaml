# tofslam sensor layout. Frames tof_NN follow the sensor order; angles in degrees (REP 103:
# positive pitch tilts the optical axis down), positions in metres in base_link.
name: tower
description: 'TeraRanger Tower arrangement (thesis section 2.3.1): 8 sensors 45 deg apart'
mode: 1x1-140ms-long
body: {radius_m: 0.3, z_min_m: -0.15, z_max_m: 0.15}
sensors:
- name: tower_0
  position_m: [0.05, 0.0, 0.0]
  yaw_deg: 0.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: tower_1
  position_m: [0.035355, 0.035355, 0.0]
  yaw_deg: 45.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: tower_2
  position_m: [0.0, 0.05, 0.0]
  yaw_deg: 90.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: tower_3
  position_m: [-0.035355, 0.035355, 0.0]
  yaw_deg: 135.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: tower_4
  position_m: [-0.05, 0.0, 0.0]
  yaw_deg: 180.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: tower_5
  position_m: [-0.035355, -0.035355, 0.0]
  yaw_deg: -135.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: tower_6
  position_m: [0.0, -0.05, 0.0]
  yaw_deg: -90.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: tower_7
  position_m: [0.035355, -0.035355, 0.0]
  yaw_deg: -45.0
  pitch_deg: 0.0
  roll_deg: 0.0
