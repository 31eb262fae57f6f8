"""Teleoperation: driving the leader robot from the keyboard in the Meshcat page.

``keyboard`` is the pure logic (key presses -> commanded velocity, the page's status
lines); ``keyboard_system`` holds the LeafSystems that poll Meshcat's buttons and show the
status.
"""
