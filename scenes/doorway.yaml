# A wall across the way with a 1.0 m door (the robot is 0.62 m wide: 0.19 m to spare on
# each side). The person approaches the door at an angle, walks through it and turns right
# 1.6 m beyond it, along the far side of the wall. The hard parts: lining up with the door
# in time (VFH+ enlarges every obstacle by robot radius + safety distance, 0.4 m, so the
# door is a valley of a few sectors only), not cutting the corner of the jamb while she is
# already beyond it, and finding her again behind the wall, which hides the marker until the
# robot is through the door. Both halves of the wall are solid (lidar, contact).
name: doorway
description: >
  A 12 m wall with a 1.0 m door; the person walks to it at an angle, through it, and turns
  right along the far side of the wall, out of sight of a robot still before the door.
seed: 0
duration_s: 20.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]

target:
  name: alice
  path:
    waypoints_m: [[1.2, 0.0], [2.6, -0.8], [4.2, 0.0], [6.0, 0.0], [6.6, -0.6], [6.8, -4.5]]
    speed_mps: 0.9
    start_time_s: 1.0
    turn_time_s: 0.8
  marker:
    marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}
    placement: back
    height_m: 1.05
  shirt_rgba: [0.15, 0.35, 0.75, 1.0]

obstacles:   # the wall at x = 5.0 (0.2 m thick, 2 m high); the door is y in [-0.5, 0.5]
  - {name: wall_left, shape: box, size_m: [0.2, 5.5, 2.0], xy_m: [5.0, 3.25],
     rgba: [0.85, 0.82, 0.75, 1.0], solid: true}
  - {name: wall_right, shape: box, size_m: [0.2, 5.5, 2.0], xy_m: [5.0, -3.25],
     rgba: [0.85, 0.82, 0.75, 1.0], solid: true}
