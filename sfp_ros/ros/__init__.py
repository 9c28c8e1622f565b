"""ROS plumbing below every node and tool: message <-> numpy conversions and starting the
installed executables as `ros2 run` does. No rclpy node lives here."""
