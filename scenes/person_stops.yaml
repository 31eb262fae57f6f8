# A person walks briskly (1.2 m/s) on open ground, stops within about a second (1.2 m/s to
# standing in 1 s, a dead stop for a follower that sees it through a 10 Hz camera and a
# tracker), stands 5 s, then walks on 40 deg to the left at 1.1 m/s and stops again the same
# way (people slow down over a step or two; the last sample is a standstill). The hard part: stopping
# at the reference (>= 0.85 m, never closer than 0.5 m) instead of closing in while the
# estimate still moves, standing still without creeping while she stands, and starting again
# without lagging far behind. Timed samples every 0.5 s (`path.samples_txy`): two equal
# samples (t = 6.5 s and 11.5 s at (7.45, 0)) are the stop. She starts 1.5 m ahead of the
# robot's base, so that a sweep's 0.3 m jitter never starts her inside the 0.85 m the robot
# must keep.
name: person_stops
description: >
  One person with the target marker walks 6 m at 1.2 m/s, stops dead (about 1 s to a
  standstill), stands 5 s, then walks on 40 deg to the left; open ground.
seed: 0
duration_s: 24.0
time_step_s: 0.01

robot:
  start_xy_m: [0.0, 0.0]

target:
  name: alice
  path:
    samples_txy: [[1.00, 1.500, 0.000], [1.50, 2.100, 0.000], [2.00, 2.700, 0.000],
                  [2.50, 3.300, 0.000], [3.00, 3.900, 0.000], [3.50, 4.500, 0.000],
                  [4.00, 5.100, 0.000], [4.50, 5.700, 0.000], [5.00, 6.300, 0.000],
                  [5.50, 6.900, 0.000], [6.00, 7.320, 0.000], [6.50, 7.450, 0.000],
                  [11.50, 7.450, 0.000],
                  [12.00, 7.527, 0.064], [12.50, 7.718, 0.225], [13.00, 8.063, 0.514],
                  [13.50, 8.484, 0.868], [14.00, 8.905, 1.221], [14.50, 9.327, 1.575],
                  [15.00, 9.748, 1.928], [15.50, 10.169, 2.282], [16.00, 10.591, 2.635],
                  [16.50, 11.012, 2.989], [17.00, 11.433, 3.342], [17.50, 11.855, 3.696],
                  [18.00, 12.276, 4.050], [18.50, 12.697, 4.403], [19.00, 13.119, 4.757],
                  [19.50, 13.540, 5.110], [20.00, 13.961, 5.464], [20.50, 14.383, 5.817],
                  [21.00, 14.804, 6.171],
                  [21.50, 15.099, 6.418], [22.00, 15.190, 6.495]]
  marker:
    marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}
    placement: back
    height_m: 1.05
  shirt_rgba: [0.15, 0.35, 0.75, 1.0]
