"""rosbag2 recordings: bulk reading, replay through the monitor core, writing."""
