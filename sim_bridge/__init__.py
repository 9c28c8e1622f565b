"""The FR3 + RealSense emulator, in its floors: sim/ (MuJoCo simulator, floor 2), core/ (the
bridge's ROS-free rules, floor 3) and node.py (the rclpy wiring, floor 4)."""
