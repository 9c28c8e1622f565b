"""MuJoCo FR3 simulator: model, camera, tasks, env, expert and recorder (ROS-free)."""
import os

# Off-screen rendering without a display; a user who set MUJOCO_GL keeps their choice.
os.environ.setdefault("MUJOCO_GL", "egl")
