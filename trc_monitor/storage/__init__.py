"""Recorded data without ROS: rosbag2 bags (MCAP and sqlite3 reading, CDR decoding, writing,
the playback clock) and CSV records. It knows bytes and messages, not comfort.
"""
