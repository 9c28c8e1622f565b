"""RealSense-like cameras on MuJoCo cameras: rgb8 colour, 16UC1 depth in mm, intrinsics.

The scene's external camera plays a D435 on a tripod (realsense-ros camera name "camera"); the
hand's "wrist" camera a D405 on the FR3's hand (camera_name:=wrist), moving with it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np


@dataclass(frozen=True)
class CameraConfig:
    """Attributes:
        name: MuJoCo camera name.
        width, height: image size in pixels (the real driver's default profile is 640x480).
        fovy_deg: vertical field of view; 42.5 deg gives fy ~ 615 px at 480 rows, as a D435.
        depth: render aligned depth too (a second render pass; policies on colour skip it).
        lens: (fx, fy, cx, cy) in pixels to render another unit's lens (its camera_info K)
            instead of the nominal one (fovy_deg, principal point at the centre); None:
            nominal.
    """

    name: str = "scene_camera"
    width: int = 640
    height: int = 480
    fovy_deg: float = 42.5
    depth: bool = True
    lens: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.width < 8 or self.height < 8:
            raise ValueError(f"camera image must be at least 8x8, got {self.width}x{self.height}")
        if not 1.0 < self.fovy_deg < 179.0:
            raise ValueError(f"fovy_deg must be in (1, 179), got {self.fovy_deg}")
        if self.lens is not None:
            object.__setattr__(self, "lens", tuple(float(v) for v in self.lens))
            fx, fy, cx, cy = self.lens
            if not (len(self.lens) == 4 and fx > 0 and fy > 0 and 0 <= cx < self.width
                    and 0 <= cy < self.height):
                raise ValueError(f"lens must be fx, fy > 0 and a principal point inside the "
                                 f"{self.width}x{self.height} image, got {self.lens}")

    def intrinsics(self) -> np.ndarray:
        """3x3 camera matrix K (OpenCV convention: pixel centres at integer coordinates)."""
        if self.lens is not None:
            fx, fy, cx, cy = self.lens
            return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        fy = 0.5 * self.height / math.tan(math.radians(self.fovy_deg) / 2.0)
        return np.array([[fy, 0.0, (self.width - 1) / 2.0],
                         [0.0, fy, (self.height - 1) / 2.0],
                         [0.0, 0.0, 1.0]])


SENSOR_PITCH = 1e-5  # m a pixel: MuJoCo takes a lens as a sensor size and focal lengths
# realsense-ros camera name -> MuJoCo camera (fr3.xml's hand camera: "wrist")
SIM_CAMERAS = {"camera": "scene_camera", "wrist": "wrist"}
WRIST_FOVY_DEG = 58.0  # a D405's vertical field of view


def rig_configs(template: CameraConfig, names: tuple[str, ...]) -> dict[str, CameraConfig]:
    """Each named camera's config: the external camera's is the template; another camera has
    the template's size and depth, its own MuJoCo camera and nominal lens."""
    unknown = [n for n in names if n not in SIM_CAMERAS]
    if unknown or not names:
        raise ValueError(f"the simulator has cameras {sorted(SIM_CAMERAS)}, not {unknown}")
    out = {}
    for name in names:
        out[name] = template if name == "camera" else \
            replace(template, name=SIM_CAMERAS[name], fovy_deg=WRIST_FOVY_DEG, lens=None)
    return out


@dataclass(frozen=True)
class CameraFrame:
    """Attributes:
        color: (H, W, 3) uint8 rgb8.
        depth_mm: (H, W) uint16 depth along the optical axis in millimetres (0 = no return),
            or None when the camera renders colour only.
    """

    color: np.ndarray
    depth_mm: np.ndarray | None


# MuJoCo cameras look along -z with y up; optical frames look along +z with y down.
MUJOCO_TO_OPTICAL = np.diag([1.0, -1.0, -1.0])
MAX_DEPTH_M = 10.0


class RealSenseCamera:
    """Renders colour and aligned depth from one MuJoCo camera (MUJOCO_GL=egl off-screen)."""

    def __init__(self, model: mujoco.MjModel, config: CameraConfig) -> None:
        self.config = config
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, config.name)
        if self.camera_id < 0:
            raise ValueError(f"model has no camera named {config.name!r}")
        model.cam_fovy[self.camera_id] = config.fovy_deg
        if config.lens is not None:  # MuJoCo's principal offset runs opposite to OpenCV's
            fx, fy, cx, cy = config.lens
            model.cam_resolution[self.camera_id] = [config.width, config.height]
            model.cam_sensorsize[self.camera_id] = [config.width * SENSOR_PITCH,
                                                    config.height * SENSOR_PITCH]
            model.cam_intrinsic[self.camera_id] = [
                fx * SENSOR_PITCH, fy * SENSOR_PITCH,
                -(cx - (config.width - 1) / 2.0) * SENSOR_PITCH,
                -(cy - (config.height - 1) / 2.0) * SENSOR_PITCH]
        self._renderer = mujoco.Renderer(model, height=config.height, width=config.width)

    def render(self, data: mujoco.MjData) -> CameraFrame:
        self._renderer.disable_depth_rendering()
        self._renderer.update_scene(data, camera=self.camera_id)
        color = self._renderer.render().copy()
        if not self.config.depth:
            return CameraFrame(color=color, depth_mm=None)
        self._renderer.enable_depth_rendering()
        self._renderer.update_scene(data, camera=self.camera_id)
        depth = self._renderer.render()
        depth_mm = np.where((depth > 0) & (depth < MAX_DEPTH_M), np.round(depth * 1000.0), 0)
        return CameraFrame(color=color, depth_mm=depth_mm.astype(np.uint16))

    def optical_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) of camera_color_optical_frame in the world."""
        rotation = data.cam_xmat[self.camera_id].reshape(3, 3) @ MUJOCO_TO_OPTICAL
        return data.cam_xpos[self.camera_id].copy(), rotation

    def close(self) -> None:
        self._renderer.close()


class CameraRig:
    """Several cameras exposing together: render(data) -> {camera name: CameraFrame}."""

    def __init__(self, model: mujoco.MjModel, configs: dict[str, CameraConfig]) -> None:
        self.configs = dict(configs)
        self.cameras = {name: RealSenseCamera(model, config) for name, config in configs.items()}

    def render(self, data: mujoco.MjData) -> dict[str, CameraFrame]:
        return {name: camera.render(data) for name, camera in self.cameras.items()}

    def close(self) -> None:
        for camera in self.cameras.values():
            camera.close()
