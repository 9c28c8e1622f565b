"""ROS-free core of Streaming Flow Policy: flows, loss, integrator, networks, checkpoints,
safety math. Import the modules themselves (the safety filter must not pull in torch)."""
