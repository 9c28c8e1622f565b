"""The shipped checkpoints (trained by scripts/benchmark.sh's recipes, see docs/results.md)."""
from pathlib import Path

CHECKPOINTS = Path(__file__).resolve().parent
# the default: camera (colour + aligned depth) and joint states only, as on a real FR3
SHIPPED_CHECKPOINT = CHECKPOINTS / "reach_camera_sfp.safetensors"
# the camera pick_lift policy (its inputs are the same camera + joint states; both camera
# policies were trained with the demonstration's keypoint as an auxiliary target, see
# sfp_ros/policy/auxiliary.py: nothing the simulator alone publishes)
PICK_LIFT_CHECKPOINT = CHECKPOINTS / "pick_lift_camera_sfp.safetensors"
# privileged: reads the goal from the simulator's /sfp/task_features (sim studies only)
PRIVILEGED_CHECKPOINT = CHECKPOINTS / "reach_state_sfp.safetensors"
