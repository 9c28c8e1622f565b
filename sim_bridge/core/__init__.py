"""The bridge's rules without ROS (floor 3): episodes and clock, command acceptance, gripper
goals, reflex stop / recovery (reflex.py: libfranka's checks; robot_mode.py: the FR3's modes)."""
