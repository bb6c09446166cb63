"""The vehicle/slab-track interaction model of paper §2 and §4.1 (numpy/scipy, no rclpy)."""
