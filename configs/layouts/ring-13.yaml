# tofslam sensor layout. Frames tof_NN follow the sensor order; angles in degrees (REP 103:
# positive pitch tilts the optical axis down), positions in metres in base_link.
name: ring-13
description: 'thesis 2D layout (section 3.2.1, figure 3.4): 13 sensors evenly on the horizontal plane, 27.69 deg apart, 97.5
  % of 360 deg covered'
mode: 4x4-33ms-long
body: {radius_m: 0.3, z_min_m: -0.15, z_max_m: 0.15}
sensors:
- name: ring_00
  position_m: [0.05, 0.0, 0.0]
  yaw_deg: 0.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_01
  position_m: [0.044273, 0.023236, 0.0]
  yaw_deg: 27.692308
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_02
  position_m: [0.028403, 0.041149, 0.0]
  yaw_deg: 55.384615
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_03
  position_m: [0.006027, 0.049635, 0.0]
  yaw_deg: 83.076923
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_04
  position_m: [-0.01773, 0.046751, 0.0]
  yaw_deg: 110.769231
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_05
  position_m: [-0.037426, 0.033156, 0.0]
  yaw_deg: 138.461538
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_06
  position_m: [-0.048547, 0.011966, 0.0]
  yaw_deg: 166.153846
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_07
  position_m: [-0.048547, -0.011966, 0.0]
  yaw_deg: -166.153846
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_08
  position_m: [-0.037426, -0.033156, 0.0]
  yaw_deg: -138.461538
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_09
  position_m: [-0.01773, -0.046751, 0.0]
  yaw_deg: -110.769231
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_10
  position_m: [0.006027, -0.049635, 0.0]
  yaw_deg: -83.076923
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_11
  position_m: [0.028403, -0.041149, 0.0]
  yaw_deg: -55.384615
  pitch_deg: 0.0
  roll_deg: 0.0
- name: ring_12
  position_m: [0.044273, -0.023236, 0.0]
  yaw_deg: -27.692308
  pitch_deg: 0.0
  roll_deg: 0.0
