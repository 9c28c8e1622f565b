"""The camera's own stream -> the network's input: one deterministic crop + resize.

realsense-ros streams 640x480 (4:3) by default; a policy takes, e.g., 96x96. The frame is
centre-cropped to the input's aspect (keeping the full height for a square input: the same
vertical field of view the simulator renders), then area-averaged down to the input size. Up-
scaling is refused: it would invent detail the network never saw.
"""
from __future__ import annotations

import functools

import numpy as np


def parse_size(text: str, name: str = "image size") -> tuple[int, int]:
    """"WxH" (as image sizes are written, e.g. 96x96) -> (h, w); ValueError naming ``name``."""
    try:
        width, height = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise ValueError(f"{name} must be WxH, e.g. 96x96, got {text!r}") from None
    return height, width


def centre_crop(height: int, width: int, aspect: float) -> tuple[int, int, int, int]:
    """(top, left, h, w) of the largest centred window with w / h = aspect."""
    h, w = height, int(round(height * aspect))
    if w > width:
        w, h = width, int(round(width / aspect))
    return (height - h) // 2, (width - w) // 2, h, w


def _area_resize(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W, C) -> (h, w, C) float32: centre crop to size's aspect, then each output pixel
    is the mean of the input pixels it covers; ValueError if the frame is smaller."""
    height, width = image.shape[:2]
    h_out, w_out = size
    top, left, h, w = centre_crop(height, width, w_out / h_out)
    if h < h_out or w < w_out:
        raise ValueError(f"image is {width}x{height}, smaller than the policy's "
                         f"{w_out}x{h_out} input (no upscaling)")
    crop = image[top:top + h, left:left + w].astype(np.float32)
    if h % h_out == 0 and w % w_out == 0:  # whole blocks (640x480 -> 96x96): one reshape
        fy, fx = h // h_out, w // w_out
        return crop.reshape(h_out, fy, w_out, fx, -1).mean(axis=(1, 3))
    channels = crop.shape[2]
    summed = (_binning(h, h_out) @ crop.reshape(h, -1)).reshape(h_out, w, channels)
    out = summed.transpose(0, 2, 1) @ _binning(w, w_out).T  # (h_out, channels, w_out)
    return out.transpose(0, 2, 1)


@functools.lru_cache(maxsize=16)
def _binning(n: int, n_out: int) -> np.ndarray:
    """(n_out, n) averaging matrix: input pixel i belongs to output pixel i * n_out // n."""
    bins = np.minimum((np.arange(n) * n_out) // n, n_out - 1)
    matrix = np.zeros((n_out, n), np.float32)
    matrix[bins, np.arange(n)] = 1.0
    return matrix / matrix.sum(axis=1, keepdims=True)


def fit_image(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W, C) uint8 -> (h, w, C) uint8; ValueError if the frame is smaller than size."""
    if image.shape[:2] == tuple(size):
        return image
    return np.clip(np.rint(_area_resize(image, size)), 0, 255).astype(np.uint8)


# Depth as an image channel: 0.4-1.6 m (a D435 on a tripod ~1 m from the workspace) in 255
# levels of 4.7 mm; farther and no return (0 mm, e.g. a D435's holes) read as far.
DEPTH_NEAR_MM, DEPTH_FAR_MM = 400.0, 1600.0


def fit_depth(depth_mm: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W) uint16 depth in mm (16UC1, aligned to colour) -> (h, w, 1) uint8 levels,
    through the same crop and area resize as the colour frame."""
    depth = np.asarray(depth_mm, dtype=np.float32)
    depth = np.where(depth > 0, depth, DEPTH_FAR_MM)
    levels = (np.clip(depth, DEPTH_NEAR_MM, DEPTH_FAR_MM) - DEPTH_NEAR_MM) * (
        255.0 / (DEPTH_FAR_MM - DEPTH_NEAR_MM))
    return np.clip(np.rint(_area_resize(levels[:, :, None], size)), 0, 255).astype(np.uint8)


def fit_rgbd(color: np.ndarray, depth_mm: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Colour (H, W, 3) + aligned depth (H, W) -> the network's (h, w, 4) uint8 input."""
    if color.shape[:2] != depth_mm.shape[:2]:
        raise ValueError(f"depth is {depth_mm.shape[1]}x{depth_mm.shape[0]}, colour "
                         f"{color.shape[1]}x{color.shape[0]}: needs depth aligned to colour")
    return np.concatenate([fit_image(color, size), fit_depth(depth_mm, size)], axis=2)


INTRINSICS_TOLERANCE = 0.02  # focal lengths and principal point, as a fraction of the image


def fitted_intrinsics(k: np.ndarray, height: int, width: int, size: tuple[int, int]
                      ) -> np.ndarray:
    """The camera matrix of fit_image's output: K of a (height, width) frame, centre-cropped
    to size's aspect and scaled to size (pixel centres at integer coordinates)."""
    k = np.asarray(k, dtype=np.float64).reshape(3, 3)
    top, left, h, _ = centre_crop(height, width, size[1] / size[0])
    s = size[0] / h
    return np.array([[k[0, 0] * s, 0.0, (k[0, 2] - left + 0.5) * s - 0.5],
                     [0.0, k[1, 1] * s, (k[1, 2] - top + 0.5) * s - 0.5],
                     [0.0, 0.0, 1.0]])


def check_intrinsics(k: np.ndarray, height: int, width: int, trained: np.ndarray,
                     size: tuple[int, int]) -> None:
    """ValueError unless a (height, width) camera with matrix k, fitted to the policy's
    input size, sees what the policy was trained on (its input's matrix ``trained``)."""
    got = fitted_intrinsics(k, height, width, size)
    want = np.asarray(trained, dtype=np.float64).reshape(3, 3)
    scale = INTRINSICS_TOLERANCE * max(size)
    for name, (i, j) in (("fx", (0, 0)), ("fy", (1, 1)), ("cx", (0, 2)), ("cy", (1, 2))):
        if abs(got[i, j] - want[i, j]) > scale:
            raise ValueError(
                f"camera_info {width}x{height} gives {name} {got[i, j]:.1f} px at the "
                f"policy's {size[1]}x{size[0]} input, the checkpoint was trained at "
                f"{want[i, j]:.1f} (another lens, resolution or crop)")


class FramePairs:
    """Pairs colour frames with their aligned depth frames by stamp: the two come on two
    topics, and realsense-ros (and the sim bridge) stamp an aligned depth frame with the
    stamp of the colour frame it was aligned to. Frames older than a completed pair are
    dropped: a policy only ever wants the newest complete frame."""

    def __init__(self, keep: int = 4) -> None:
        self.keep = keep
        self._waiting: dict[str, dict[int, np.ndarray]] = {"color": {}, "depth": {}}

    def add(self, kind: str, stamp_ns: int, array: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray] | None:
        """A frame of ``kind`` ("color" / "depth"); returns (colour, depth) once both of one
        stamp are in, else None."""
        other = self._waiting["depth" if kind == "color" else "color"]
        partner = other.pop(stamp_ns, None)
        if partner is None:
            mine = self._waiting[kind]
            mine[stamp_ns] = array
            for old in sorted(mine)[:-self.keep]:
                del mine[old]
            return None
        for waiting in self._waiting.values():
            for old in [s for s in waiting if s <= stamp_ns]:
                del waiting[old]
        return (array, partner) if kind == "color" else (partner, array)


class CameraInput:
    """Camera messages -> the policy's image input: the one way policy_node (from its topics)
    and the evaluation (from the simulated camera's stream) build it. Colour frames, paired
    with the aligned depth frame of the same stamp when the policy has a depth channel, are
    fitted to the network's input size."""

    def __init__(self, size: tuple[int, int], depth: bool) -> None:
        self.size = tuple(size)
        self.pairs = FramePairs() if depth else None

    def add(self, kind: str, stamp_ns: int, array: np.ndarray) -> np.ndarray | None:
        """A "color" (H, W, 3) or "depth" (H, W) mm frame; returns the (h, w, C) input once a
        complete frame is in, else None. ValueError for a frame that cannot be used."""
        if self.pairs is None:
            if kind != "color":
                raise ValueError(f"this policy takes colour frames only, got {kind}")
            return fit_image(array, self.size)
        pair = self.pairs.add(kind, stamp_ns, array)
        return None if pair is None else fit_rgbd(*pair, self.size)

