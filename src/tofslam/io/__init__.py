"""File formats: ROS bags (through rosbags), TUM trajectories, map files, output staging."""
