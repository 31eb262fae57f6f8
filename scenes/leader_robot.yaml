# The thesis's robot-follows-robot experiment (fig. 5.1): a leader robot carries the marker
# on the back of its mast and drives a scripted (v, omega) profile (the thesis drove it from
# the keyboard); the follower starts 1.2 m behind it and follows it with the whole pipeline
# (camera -> ArUco -> Kalman tracker -> VFH+ -> PIDs). Open ground, no obstacles.
name: leader_robot
description: Leader robot with a marker on its mast, scripted drive; follower behind it.
seed: 0
duration_s: 25.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]
  start_yaw_deg: 0.0

leader:
  name: leader
  start_xy_m: [1.2, 0.0]
  start_yaw_deg: 0.0
  drive:
    - {duration_s: 1.0, v_mps: 0.0}
    - {duration_s: 6.0, v_mps: 0.7}
    - {duration_s: 4.0, v_mps: 0.6, omega_radps: 0.4}
    - {duration_s: 6.0, v_mps: 0.7}
    - {duration_s: 4.0, v_mps: 0.6, omega_radps: -0.5}
    - {duration_s: 3.0, v_mps: 0.3}
  marker:
    marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}
    height_m: 1.0
