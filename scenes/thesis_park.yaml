# The thesis's park (SPEC §5, figs. 5.7-5.8): a scripted person wearing the target marker
# walks a fixed path straight through obstacles (as in the thesis: people pass through
# objects); two passers-by; flowers, a table, a tree whose foliage hides the marker for a
# while, an armchair and a pillar. The hard parts: the sharp right turn at (5.5, 0) with
# the marker near 90 deg to the camera, the foliage, `bob` stepping between robot and target,
# and the narrow gap between the tree trunk and `carol`, who stands beside it.
# Until the follow stages exist, the robot drives the scripted profile in `robot.drive`.
name: thesis_park
description: >
  Scripted person with a sharp right turn, two passers-by (one steps between robot and
  target, one narrows the gap at the tree), flowers, table, tree with foliage, armchair, pillar.
seed: 0
duration_s: 30.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]
  start_yaw_deg: 0.0
  drive:
    - {duration_s: 1.0, v_mps: 0.0, omega_radps: 0.0}
    - {duration_s: 5.0, v_mps: 0.8, omega_radps: 0.0}
    - {duration_s: 2.0, v_mps: 0.5, omega_radps: -0.7}
    - {duration_s: 4.0, v_mps: 0.8, omega_radps: 0.0}
    - {duration_s: 3.0, v_mps: 0.6, omega_radps: -0.4}
    - {duration_s: 4.0, v_mps: 0.8, omega_radps: -0.3}
    - {duration_s: 6.0, v_mps: 0.6, omega_radps: 0.0}

target:
  name: alice
  path:
    waypoints_m: [[1.3, 0.0], [5.5, 0.0], [6.5, -3.0], [8.0, -4.6], [9.0, -6.5],
                  [6.0, -8.0], [3.0, -7.5]]
    speed_mps: 0.9
    start_time_s: 1.0
    turn_time_s: 1.2
  marker:
    marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}
    placement: back
    height_m: 1.05
  shirt_rgba: [0.15, 0.35, 0.75, 1.0]

passers_by:
  - name: bob          # steps between the robot and the target on the first straight
    path:
      waypoints_m: [[4.1, 3.5], [4.1, -3.5]]
      speed_mps: 1.2
      start_time_s: 1.6
    shirt_rgba: [0.85, 0.3, 0.55, 1.0]
  - name: carol        # walks up to the tree and stands there: the narrow gap
    path:
      waypoints_m: [[10.5, -2.0], [8.6, -4.2]]
      speed_mps: 0.8
      start_time_s: 0.0
    shirt_rgba: [0.95, 0.55, 0.75, 1.0]
    marker:            # another marker in view: must never capture the robot
      marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 7, size_m: 0.10}
      placement: chest
      height_m: 1.05

obstacles:
  - {name: flowers, shape: cylinder, size_m: [0.3, 0.5], xy_m: [3.2, 0.9],
     rgba: [0.55, 0.55, 0.55, 1.0]}
  - {name: table, shape: box, size_m: [1.2, 0.8, 0.75], xy_m: [5.8, -2.0],
     rgba: [0.55, 0.35, 0.2, 1.0]}
  - {name: tree_trunk, shape: cylinder, size_m: [0.2, 3.0], xy_m: [7.4, -5.1],
     rgba: [0.4, 0.26, 0.13, 1.0]}
  - {name: tree_foliage, shape: sphere, size_m: [0.75], xy_m: [7.0, -3.9], z_m: 1.25,
     rgba: [0.2, 0.55, 0.2, 1.0], solid: false}
  - {name: tree_crown, shape: sphere, size_m: [1.3], xy_m: [7.4, -5.1], z_m: 3.0,
     rgba: [0.2, 0.5, 0.2, 1.0], solid: false}
  - {name: armchair, shape: box, size_m: [0.8, 0.8, 0.9], xy_m: [9.8, -5.0], yaw_deg: 20,
     rgba: [0.6, 0.1, 0.1, 1.0]}
  - {name: pillar, shape: cylinder, size_m: [0.25, 2.5], xy_m: [4.6, -6.9],
     rgba: [0.8, 0.8, 0.75, 1.0]}
