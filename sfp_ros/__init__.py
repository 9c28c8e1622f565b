"""sfp_ros: Streaming Flow Policy for the Franka Research 3.

The ``sfp_ros.core`` package is ROS-free (torch only); ROS nodes live in ``sfp_ros.nodes``.
"""
