"""Thermal-camera view of an eruption, observation data, detection, tracking and launch fits (ROS-free).

camera_info (CameraInfo YAML), camera (pinhole pose and projection), thermal (band model and
renderer), frames (render a simulation at the camera's frame rate, with ground truth), detect,
track, fit. Nothing here imports ROS.
"""
