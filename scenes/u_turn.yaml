# A person walks away from the robot, turns round on the spot (she forgot something) and
# walks straight back past the robot, 0.7 m to the side of her way out, on beyond the
# robot's start. The hard parts: when she turns, the marker on her back faces away from the
# camera (the robot sees her chest) and she walks towards the robot at 1 m: it must give
# way (back off or step aside) rather than be walked into, keep the track while the marker
# is hidden, turn round once she has passed and follow her back from behind.
name: u_turn
description: >
  One person with the target marker walks 5.8 m away, makes a tight U-turn and walks back
  past the robot, 0.7 m to the side, beyond its start; the marker faces away after the turn.
seed: 0
duration_s: 26.0
time_step_s: 0.01

# Sweeps move each waypoint by at most 0.1 m (the default is 0.3 m): the scene is a person
# passing 0.7 m beside the robot, and 0.3 m on each of the legs would make it, in many
# variants, one who walks straight into the robot's side (scripted people do not avoid it),
# 0.5 s after turning round: a collision no robot could avoid.
variation:
  target_waypoint_jitter_m: 0.1

robot:
  start_xy_m: [0.0, 0.0]

target:
  name: alice
  path:
    waypoints_m: [[1.2, 0.0], [7.0, 0.0], [7.35, 0.35], [7.0, 0.7], [-4.0, 0.7]]
    speed_mps: 1.0
    start_time_s: 1.0
    turn_time_s: 0.4
  marker:
    marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}
    placement: back
    height_m: 1.05
  shirt_rgba: [0.15, 0.35, 0.75, 1.0]
