"""The camera's own stream -> the network's input: one deterministic crop + resize.

realsense-ros streams 640x480 (4:3) by default; a policy takes, e.g., 96x96. The frame is
centre-cropped to the input's aspect (keeping the full height for a square input: the same
vertical field of view the simulator renders), then area-averaged down to the input size. Up-
scaling is refused: it would invent detail the network never saw.
"""
from __future__ import annotations

import numpy as np


def centre_crop(height: int, width: int, aspect: float) -> tuple[int, int, int, int]:
    """(top, left, h, w) of the largest centred window with w / h = aspect."""
    h, w = height, int(round(height * aspect))
    if w > width:
        w, h = width, int(round(width / aspect))
    return (height - h) // 2, (width - w) // 2, h, w


def fit_image(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W, C) uint8 -> (h, w, C) uint8; ValueError if the frame is smaller than size."""
    height, width = image.shape[:2]
    h_out, w_out = size
    if (height, width) == (h_out, w_out):
        return image
    top, left, h, w = centre_crop(height, width, w_out / h_out)
    if h < h_out or w < w_out:
        raise ValueError(f"image is {width}x{height}, smaller than the policy's "
                         f"{w_out}x{h_out} input (no upscaling)")
    crop = image[top:top + h, left:left + w].astype(np.float32)
    # area averaging: each output pixel is the mean of the input pixels it covers
    rows = np.minimum((np.arange(h) * h_out) // h, h_out - 1)
    cols = np.minimum((np.arange(w) * w_out) // w, w_out - 1)
    summed = np.zeros((h_out, w, crop.shape[2]), np.float32)
    np.add.at(summed, rows, crop)
    out = np.zeros((h_out, w_out, crop.shape[2]), np.float32)
    np.add.at(out, (slice(None), cols), summed)
    counts = np.bincount(rows, minlength=h_out)[:, None, None] * \
        np.bincount(cols, minlength=w_out)[None, :, None]
    return np.clip(np.rint(out / counts), 0, 255).astype(np.uint8)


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
