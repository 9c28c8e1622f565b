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
