"""The comfort core: Sperling W_z, EN 12299 and ISO 2631 indices, rolling and per distance.

Pure numpy/scipy; importable without ROS.
"""
