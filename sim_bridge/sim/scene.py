"""Composes the MuJoCo scene: FR3 model, floor, lights, a fixed scene camera and task objects."""
from __future__ import annotations

import numpy as np

from sfp_ros.robot.kinematics import FR3_MJCF

# about 0.7-1.1 m from the workspace, as a D435 on a tripod in front of the table: the reach
# box, the cube area and the bimodal goal fill the centre 4:3 -> 1:1 crop (a 4 cm sphere is
# 4-7 px at 96x96)
SCENE_CAMERA_POS = np.array([1.15, 0.0, 0.85])
SCENE_CAMERA_TARGET = np.array([0.45, 0.0, 0.2])
# software (Mesa) rendering: shadows cost most of a frame (128x96 colour: 1.3 ms without,
# 18 ms with two 1024 shadow maps; 640x480: see docs/performance.md), and a frame that takes
# longer than the camera period is a dropped frame. No shadows, no multisampling; the aligned
# depth channel shows a floating object's height.
SHADOW_SIZE = 1024


def look_at_xyaxes(position: np.ndarray, target: np.ndarray) -> str:
    """MuJoCo camera xyaxes (x right, y up; it looks along -z) for a camera aimed at target."""
    forward = (target - position) / np.linalg.norm(target - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return " ".join(f"{v:.6f}" for v in (*right, *up))


def scene_xml(task_xml: str, offscreen: tuple[int, int] = (640, 480)) -> str:
    """Full MJCF text of robot + scene + task objects; pair with scene_assets()."""
    pos = " ".join(f"{v}" for v in SCENE_CAMERA_POS)
    return f"""<mujoco model="fr3_scene">
  <include file="fr3.xml"/>
  <visual>
    <global offwidth="{max(offscreen[0], 640)}" offheight="{max(offscreen[1], 480)}"/>
    <quality shadowsize="{SHADOW_SIZE}" offsamples="0"/>
  </visual>
  <worldbody>
    <light pos="0.5 0 2.5" dir="0 0 -1" directional="true" castshadow="false"/>
    <light pos="1.5 1 1.5" dir="-1 -0.6 -1" castshadow="false"/>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.6 0.6 0.55 1" contype="1"
          conaffinity="3"/>
    <camera name="scene_camera" pos="{pos}"
            xyaxes="{look_at_xyaxes(SCENE_CAMERA_POS, SCENE_CAMERA_TARGET)}" fovy="42.5"/>
    {task_xml}
  </worldbody>
</mujoco>
"""


def scene_assets() -> dict[str, bytes]:
    return {"fr3.xml": FR3_MJCF.read_bytes()}
