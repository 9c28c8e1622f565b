"""Episodes as MCAP files of standard ROS 2 messages (no rclpy needed to read or write)."""
