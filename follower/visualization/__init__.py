"""Seeing what the robot thinks: Meshcat overlays (:mod:`~follower.visualization.overlays`,
geometry in :mod:`~follower.visualization.overlay_geometry`) and the robot's-eye video
(:mod:`~follower.visualization.robot_eye_video`, drawing in
:mod:`~follower.visualization.frame_annotation`)."""
