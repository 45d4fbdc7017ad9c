# tofslam sensor layout. Frames tof_NN follow the sensor order; angles in degrees (REP 103:
# positive pitch tilts the optical axis down), positions in metres in base_link.
name: multiranger
description: 'Bitcraze Crazyflie Multi-ranger deck (thesis section 2.3.2): front, back, left, right, up'
mode: 1x1-18.5ms-short
body: {radius_m: 0.3, z_min_m: -0.15, z_max_m: 0.15}
sensors:
- name: front
  position_m: [0.02, 0.0, 0.0]
  yaw_deg: 0.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: back
  position_m: [-0.02, 0.0, 0.0]
  yaw_deg: 180.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: left
  position_m: [0.0, 0.02, 0.0]
  yaw_deg: 90.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: right
  position_m: [0.0, -0.02, 0.0]
  yaw_deg: -90.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: up
  position_m: [0.0, 0.0, 0.02]
  yaw_deg: 0.0
  pitch_deg: -90.0
  roll_deg: 0.0
