"""MuJoCo FR3 + RealSense simulator (ROS-free) and its ROS bridge node."""
