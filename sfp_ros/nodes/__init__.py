"""The robot-side rclpy nodes (floor 4): policy_node and gripper_adapter; each maps its ROS
parameters onto a validated config, converts messages and publishes, the rules live below
(sfp_ros.control). The simulator's node is sim_bridge/node.py; nothing here imports it."""
