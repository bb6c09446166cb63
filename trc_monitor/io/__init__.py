"""Readers of recorded data (CSV now; rosbag2 in a later module)."""
