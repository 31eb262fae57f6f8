# Open ground: the robot and one person wearing the target marker, who walks a straight line
# and then bends left. The smallest follow scene: for first runs, tests and tuning.
name: empty
description: One person with the target marker walking on open ground; the robot follows.
seed: 0
duration_s: 20.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]

target:
  name: alice
  path:
    waypoints_m: [[1.2, 0.0], [8.0, 0.0], [12.0, 3.0]]
    speed_mps: 0.8
    start_time_s: 1.0
  marker:
    marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}
    height_m: 1.05
