"""Thin rclpy nodes over the ROS-free core: sim_bridge and policy_node."""
