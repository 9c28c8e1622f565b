"""The MuJoCo FR3 simulator (floor 2, ROS-free): scene and tasks, the env that executes
setpoints as the JTC does, the RealSense renderer, the scripted expert and `collect`."""
import os

# Off-screen rendering without a display; a user who set MUJOCO_GL keeps their choice.
os.environ.setdefault("MUJOCO_GL", "egl")
