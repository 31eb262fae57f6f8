# Odometry check (thesis §5.3, fig. 5.6): no one to follow; the robot drives a scripted
# (v, omega) profile - four 3 m sides with turns on the spot - and the recording compares
# the wheel odometry with the true pose. A scene with `robot.drive` always drives its
# script instead of following.
name: odometry_square
description: The robot drives a 3 m square by script; odometry against ground truth.
seed: 0
duration_s: 24.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]
  drive:
    - &side {duration_s: 4.0, v_mps: 0.75}
    - &turn {duration_s: 1.5708, v_mps: 0.0, omega_radps: 1.0}
    - *side
    - *turn
    - *side
    - *turn
    - *side
    - *turn

obstacles:
  - {name: marker_post, shape: cylinder, size_m: [0.05, 0.5], xy_m: [1.5, 1.5],
     rgba: [0.9, 0.9, 0.2, 1.0]}
