"""Recording and reading rosbag2-compatible MCAP files (no rosbag2 needed)."""
