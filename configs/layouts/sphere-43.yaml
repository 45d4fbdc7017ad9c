# tofslam sensor layout. Frames tof_NN follow the sensor order; angles in degrees (REP 103:
# positive pitch tilts the optical axis down), positions in metres in base_link.
name: sphere-43
description: 'thesis 3D layout (sections 3.2.2, 4.3): 13 at 0 deg elevation, 9 at +-30, 5 at +-60, 1 at +-90, evenly in azimuth'
mode: 4x4-33ms-long
body: {radius_m: 0.3, z_min_m: -0.15, z_max_m: 0.15}
sensors:
- name: e00_00
  position_m: [0.05, 0.0, 0.0]
  yaw_deg: 0.0
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_01
  position_m: [0.044273, 0.023236, 0.0]
  yaw_deg: 27.692308
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_02
  position_m: [0.028403, 0.041149, 0.0]
  yaw_deg: 55.384615
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_03
  position_m: [0.006027, 0.049635, 0.0]
  yaw_deg: 83.076923
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_04
  position_m: [-0.01773, 0.046751, 0.0]
  yaw_deg: 110.769231
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_05
  position_m: [-0.037426, 0.033156, 0.0]
  yaw_deg: 138.461538
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_06
  position_m: [-0.048547, 0.011966, 0.0]
  yaw_deg: 166.153846
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_07
  position_m: [-0.048547, -0.011966, 0.0]
  yaw_deg: -166.153846
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_08
  position_m: [-0.037426, -0.033156, 0.0]
  yaw_deg: -138.461538
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_09
  position_m: [-0.01773, -0.046751, 0.0]
  yaw_deg: -110.769231
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_10
  position_m: [0.006027, -0.049635, 0.0]
  yaw_deg: -83.076923
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_11
  position_m: [0.028403, -0.041149, 0.0]
  yaw_deg: -55.384615
  pitch_deg: 0.0
  roll_deg: 0.0
- name: e00_12
  position_m: [0.044273, -0.023236, 0.0]
  yaw_deg: -27.692308
  pitch_deg: 0.0
  roll_deg: 0.0
- name: p30_00
  position_m: [0.043301, 0.0, 0.025]
  yaw_deg: 0.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_01
  position_m: [0.033171, 0.027834, 0.025]
  yaw_deg: 40.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_02
  position_m: [0.007519, 0.042643, 0.025]
  yaw_deg: 80.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_03
  position_m: [-0.021651, 0.0375, 0.025]
  yaw_deg: 120.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_04
  position_m: [-0.04069, 0.01481, 0.025]
  yaw_deg: 160.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_05
  position_m: [-0.04069, -0.01481, 0.025]
  yaw_deg: -160.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_06
  position_m: [-0.021651, -0.0375, 0.025]
  yaw_deg: -120.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_07
  position_m: [0.007519, -0.042643, 0.025]
  yaw_deg: -80.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: p30_08
  position_m: [0.033171, -0.027834, 0.025]
  yaw_deg: -40.0
  pitch_deg: -30.0
  roll_deg: 0.0
- name: m30_00
  position_m: [0.043301, 0.0, -0.025]
  yaw_deg: 0.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_01
  position_m: [0.033171, 0.027834, -0.025]
  yaw_deg: 40.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_02
  position_m: [0.007519, 0.042643, -0.025]
  yaw_deg: 80.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_03
  position_m: [-0.021651, 0.0375, -0.025]
  yaw_deg: 120.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_04
  position_m: [-0.04069, 0.01481, -0.025]
  yaw_deg: 160.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_05
  position_m: [-0.04069, -0.01481, -0.025]
  yaw_deg: -160.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_06
  position_m: [-0.021651, -0.0375, -0.025]
  yaw_deg: -120.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_07
  position_m: [0.007519, -0.042643, -0.025]
  yaw_deg: -80.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: m30_08
  position_m: [0.033171, -0.027834, -0.025]
  yaw_deg: -40.0
  pitch_deg: 30.0
  roll_deg: 0.0
- name: p60_00
  position_m: [0.025, 0.0, 0.043301]
  yaw_deg: 0.0
  pitch_deg: -60.0
  roll_deg: 0.0
- name: p60_01
  position_m: [0.007725, 0.023776, 0.043301]
  yaw_deg: 72.0
  pitch_deg: -60.0
  roll_deg: 0.0
- name: p60_02
  position_m: [-0.020225, 0.014695, 0.043301]
  yaw_deg: 144.0
  pitch_deg: -60.0
  roll_deg: 0.0
- name: p60_03
  position_m: [-0.020225, -0.014695, 0.043301]
  yaw_deg: -144.0
  pitch_deg: -60.0
  roll_deg: 0.0
- name: p60_04
  position_m: [0.007725, -0.023776, 0.043301]
  yaw_deg: -72.0
  pitch_deg: -60.0
  roll_deg: 0.0
- name: m60_00
  position_m: [0.025, 0.0, -0.043301]
  yaw_deg: 0.0
  pitch_deg: 60.0
  roll_deg: 0.0
- name: m60_01
  position_m: [0.007725, 0.023776, -0.043301]
  yaw_deg: 72.0
  pitch_deg: 60.0
  roll_deg: 0.0
- name: m60_02
  position_m: [-0.020225, 0.014695, -0.043301]
  yaw_deg: 144.0
  pitch_deg: 60.0
  roll_deg: 0.0
- name: m60_03
  position_m: [-0.020225, -0.014695, -0.043301]
  yaw_deg: -144.0
  pitch_deg: 60.0
  roll_deg: 0.0
- name: m60_04
  position_m: [0.007725, -0.023776, -0.043301]
  yaw_deg: -72.0
  pitch_deg: 60.0
  roll_deg: 0.0
- name: p90_00
  position_m: [0.0, 0.0, 0.05]
  yaw_deg: 0.0
  pitch_deg: -90.0
  roll_deg: 0.0
- name: m90_00
  position_m: [0.0, 0.0, -0.05]
  yaw_deg: 0.0
  pitch_deg: 90.0
  roll_deg: 0.0
