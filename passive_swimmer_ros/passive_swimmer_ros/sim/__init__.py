"""Simulation without ROS: the simulator's messages as raw CDR rows and ``passive-swimmer simulate``,
which writes a swim straight to a rosbag2 bag (no DDS).
"""
