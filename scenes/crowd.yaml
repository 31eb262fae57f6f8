# A busy pavement: the person walks straight on at 0.9 m/s while six passers-by cross her
# way, each one between her and a robot following 1 m behind her (0.6-0.7 m behind her, at
# walking speeds 0.9-1.5 m/s, from both sides, two of them within 1 s of each other), and
# one of them, fay, cutting in diagonally ahead of the robot with another ArUco marker
# (same dictionary, id 7) on her back, facing the camera. The hard parts: never switching
# to a passer-by who crosses within 0.5 m of the target or wears a marker, holding back far
# enough (the robot's footprint 0.45 m from anyone else's centre) to let each one pass,
# and catching up afterwards. Passers-by do not avoid the robot: it must yield.
# Crossing times (at the target's line y = 0): ben 3.5 s, chloe 6.0 s, dan 8.5 s,
# erin 9.5 s, fay 12.5 s, gus 15.0 s.
name: crowd
description: >
  One person with the target marker walks straight on; six passers-by cross between her and
  the robot, from both sides, one of them wearing another ArUco id (7) on her back.
seed: 0
duration_s: 24.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]

target:
  name: alice
  path:
    waypoints_m: [[1.2, 0.0], [18.0, 0.0]]
    speed_mps: 0.9
    start_time_s: 1.0
  marker:
    marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}
    placement: back
    height_m: 1.05
  shirt_rgba: [0.15, 0.35, 0.75, 1.0]

passers_by:
  - name: ben          # from the right, straight across, brisk
    path: {waypoints_m: [[2.85, -4.0], [2.85, 4.0]], speed_mps: 1.3, start_time_s: 0.42}
    shirt_rgba: [0.85, 0.3, 0.55, 1.0]
  - name: chloe        # from the left, slanting towards the robot's side
    path: {waypoints_m: [[4.03, 4.0], [6.17, -4.0]], speed_mps: 1.1, start_time_s: 2.24}
    shirt_rgba: [0.2, 0.6, 0.3, 1.0]
  - name: dan          # from the right ...
    path: {waypoints_m: [[7.70, -4.0], [7.00, 4.0]], speed_mps: 1.3, start_time_s: 5.41}
    shirt_rgba: [0.9, 0.6, 0.1, 1.0]
  - name: erin         # ... and erin from the left a second later: they pass each other
    path: {waypoints_m: [[8.86, 4.0], [7.44, -4.0]], speed_mps: 1.0, start_time_s: 5.44}
    shirt_rgba: [0.5, 0.3, 0.7, 1.0]
  - name: fay          # cuts in diagonally ahead of the robot, a marker on her back
    path: {waypoints_m: [[7.24, 2.6], [16.66, -4.0]], speed_mps: 1.5, start_time_s: 9.48}
    shirt_rgba: [0.95, 0.55, 0.75, 1.0]
    marker:            # another id of the same dictionary, facing the robot's camera
      marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 7, size_m: 0.10}
      placement: back
      height_m: 1.05
  - name: gus          # from the left, slowly, straight across
    path: {waypoints_m: [[13.15, 4.0], [13.15, -4.0]], speed_mps: 0.9, start_time_s: 10.56}
    shirt_rgba: [0.3, 0.3, 0.3, 1.0]
