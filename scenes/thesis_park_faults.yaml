# The thesis's park (scenes/thesis_park.yaml, everything but the name, the description and
# the `faults:` block is that scene's, and a test keeps it so) with the sensor faults a real
# robot meets (issue 9): the camera goes black for 2 s on the second leg, after the first
# (sharp right) turn, as the robot heads for the tree, and one frame in five is lost
# throughout. A lost frame reaches the detector as a black frame
# (follower/sensors/faults.py), so the tracker coasts on its prediction (and the lidar's
# person candidates) and the planner keeps the robot off the obstacles on the lidar.
name: thesis_park_faults
description: >
  The thesis's park with a 2 s camera blackout after the first turn and 20 % dropped frames.
seed: 0
duration_s: 30.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]
  start_yaw_deg: 0.0

target:
  name: alice
  path:
    waypoints_m: [[1.3, 0.0], [5.5, 0.0], [6.5, -3.0], [8.0, -4.6], [9.0, -6.5],
                  [6.0, -8.0], [2.5, -7.4]]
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
      waypoints_m: [[10.8, -3.5], [9.12, -5.22]]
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
  - {name: tree_trunk, shape: cylinder, size_m: [0.15, 3.0], xy_m: [7.93, -5.85],
     rgba: [0.4, 0.26, 0.13, 1.0]}
  - {name: tree_crown, shape: sphere, size_m: [1.2], xy_m: [7.93, -5.85], z_m: 3.0,
     rgba: [0.2, 0.5, 0.2, 1.0], solid: false}
  - {name: tree_foliage, shape: sphere, size_m: [0.5], xy_m: [7.35, -7.3], z_m: 1.3,
     rgba: [0.2, 0.55, 0.2, 1.0], solid: false}   # a low branch hanging over the path
  - {name: armchair, shape: box, size_m: [0.8, 0.8, 0.9], xy_m: [9.8, -5.0], yaw_deg: 20,
     rgba: [0.6, 0.1, 0.1, 1.0]}
  - {name: pillar, shape: cylinder, size_m: [0.25, 2.5], xy_m: [4.6, -6.9],
     rgba: [0.8, 0.8, 0.75, 1.0]}

faults:
  camera_blackouts_s: [[11.0, 13.0]]   # on the second leg, after the turn at (5.5, 0)
  frame_drop_probability: 0.2
