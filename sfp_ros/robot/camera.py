"""The camera's own stream -> the network's input: one deterministic crop + resize.

realsense-ros streams 640x480 (4:3) by default; a policy takes, e.g., 96x96. Without a camera
matrix the frame is centre-cropped to the input's aspect (keeping the full height for a
square input: the same vertical field of view the simulator renders), then area-averaged
down to the input size. With the live camera_info and the matrix the policy was trained with,
the window is where the trained camera's pixels lie in the live frame (lens_window): another
unit's focal length or principal point, another resolution or aspect, is warped into the
trained camera; the nominal lens gives exactly the centre crop. Upscaling is refused: it
would invent detail the network never saw.
"""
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


Window = tuple[float, float, float, float]  # (top, left, height, width), pixel edges


def _area_resize(image: np.ndarray, size: tuple[int, int],
                 window: Window | None = None) -> np.ndarray:
    """(H, W, C) -> (h, w, C) float32: each output pixel is the mean of the input it covers
    in ``window`` (default: the centre crop to size's aspect); ValueError if the window is
    smaller than size (no upscaling)."""
    height, width = image.shape[:2]
    h_out, w_out = size
    if window is None:
        window = centre_crop(height, width, w_out / h_out)
    top, left, h, w = window
    if h < h_out - 1e-6 or w < w_out - 1e-6:
        raise ValueError(f"image is {width}x{height}, smaller than the policy's "
                         f"{w_out}x{h_out} input (no upscaling)")
    if any(abs(v - round(v)) > 1e-6 for v in window):  # a lens warp: fractional pixels
        rows = _coverage(height, top, h, h_out)
        cols = _coverage(width, left, w, w_out)
        summed = (rows @ image.astype(np.float32).reshape(height, -1)).reshape(
            h_out, width, -1)
        return (summed.transpose(0, 2, 1) @ cols.T).transpose(0, 2, 1)
    top, left, h, w = (int(round(v)) for v in window)
    crop = image[top:top + h, left:left + w].astype(np.float32)
    if h % h_out == 0 and w % w_out == 0:  # whole blocks (640x480 -> 96x96): one reshape
        fy, fx = h // h_out, w // w_out
        return crop.reshape(h_out, fy, w_out, fx, -1).mean(axis=(1, 3))
    channels = crop.shape[2]
    summed = (_binning(h, h_out) @ crop.reshape(h, -1)).reshape(h_out, w, channels)
    out = summed.transpose(0, 2, 1) @ _binning(w, w_out).T  # (h_out, channels, w_out)
    return out.transpose(0, 2, 1)


def _coverage(n: int, start: float, length: float, n_out: int) -> np.ndarray:
    """(n_out, n) weights: output pixel o spans [start + o * length / n_out, ...) of the n
    input pixels [i, i + 1); its weights are the overlaps, normalised to sum to 1."""
    edges = start + np.arange(n_out + 1) * (length / n_out)
    pixels = np.arange(n)
    overlap = np.clip(np.minimum(edges[1:, None], pixels + 1.0)
                      - np.maximum(edges[:-1, None], pixels), 0.0, None)
    outside = overlap.sum(axis=1) == 0  # past the frame's edge (EDGE_SLACK): the edge pixel
    overlap[outside, np.clip(np.floor(edges[:-1][outside]), 0, n - 1).astype(int)] = 1.0
    return (overlap / overlap.sum(axis=1, keepdims=True)).astype(np.float32)


@functools.lru_cache(maxsize=16)
def _binning(n: int, n_out: int) -> np.ndarray:
    """(n_out, n) averaging matrix: input pixel i belongs to output pixel i * n_out // n."""
    bins = np.minimum((np.arange(n) * n_out) // n, n_out - 1)
    matrix = np.zeros((n_out, n), np.float32)
    matrix[bins, np.arange(n)] = 1.0
    return matrix / matrix.sum(axis=1, keepdims=True)


def fit_image(image: np.ndarray, size: tuple[int, int], window: Window | None = None
              ) -> np.ndarray:
    """(H, W, C) uint8 -> (h, w, C) uint8 of ``window`` (default the centre crop);
    ValueError if the frame is smaller than size."""
    if window is None and image.shape[:2] == tuple(size):
        return image
    return np.clip(np.rint(_area_resize(image, size, window)), 0, 255).astype(np.uint8)


# Depth as an image channel: 0.4-1.6 m (a D435 on a tripod ~1 m from the workspace) in 255
# levels of 4.7 mm; farther and no return (0 mm, e.g. a D435's holes) read as far.
DEPTH_NEAR_MM, DEPTH_FAR_MM = 400.0, 1600.0


def fit_depth(depth_mm: np.ndarray, size: tuple[int, int], window: Window | None = None
              ) -> np.ndarray:
    """(H, W) uint16 depth in mm (16UC1, aligned to colour) -> (h, w, 1) uint8 levels,
    through the same window and area resize as the colour frame."""
    depth = np.asarray(depth_mm, dtype=np.float32)
    depth = np.where(depth > 0, depth, DEPTH_FAR_MM)
    levels = (np.clip(depth, DEPTH_NEAR_MM, DEPTH_FAR_MM) - DEPTH_NEAR_MM) * (
        255.0 / (DEPTH_FAR_MM - DEPTH_NEAR_MM))
    return np.clip(np.rint(_area_resize(levels[:, :, None], size, window)), 0,
                   255).astype(np.uint8)


def fit_rgbd(color: np.ndarray, depth_mm: np.ndarray, size: tuple[int, int],
             window: Window | None = None) -> np.ndarray:
    """Colour (H, W, 3) + aligned depth (H, W) -> the network's (h, w, 4) uint8 input."""
    if color.shape[:2] != depth_mm.shape[:2]:
        raise ValueError(f"depth is {depth_mm.shape[1]}x{depth_mm.shape[0]}, colour "
                         f"{color.shape[1]}x{color.shape[0]}: needs depth aligned to colour")
    return np.concatenate([fit_image(color, size, window), fit_depth(depth_mm, size, window)],
                          axis=2)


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


def lens_window(k: np.ndarray, height: int, width: int, trained: np.ndarray,
                size: tuple[int, int]) -> Window:
    """Where the trained input's pixels lie in a live (height, width) frame with matrix k:
    the window (pixel edges) whose area resize is that input. ValueError, with the numbers,
    when the live field of view cannot cover the trained one."""
    k = np.asarray(k, dtype=np.float64).reshape(3, 3)
    want = np.asarray(trained, dtype=np.float64).reshape(3, 3)
    sx, sy = k[0, 0] / want[0, 0], k[1, 1] / want[1, 1]
    left = k[0, 2] + 0.5 - (want[0, 2] + 0.5) * sx
    top = k[1, 2] + 0.5 - (want[1, 2] + 0.5) * sy
    w, h = size[1] * sx, size[0] * sy
    for axis, start, length, extent in (("x", left, w, width), ("y", top, h, height)):
        slack = EDGE_SLACK * length
        if start < -slack or start + length > extent + slack:
            raise ValueError(
                f"camera_info {width}x{height} (fx {k[0, 0]:.1f}, fy {k[1, 1]:.1f}, cx "
                f"{k[0, 2]:.1f}, cy {k[1, 2]:.1f}) cannot cover the trained camera's field of "
                f"view: it needs {axis} from {start:.1f} to {start + length:.1f} px of 0-"
                f"{extent} (another lens, a narrower profile or a crop)")
    return float(top), float(left), float(h), float(w)


# a window may reach this fraction of its size past an edge of the frame (the missing strip
# repeats the edge pixels): a lens ~5% longer than the trained one, or a principal point a
# few px off, still gives the policy its view
EDGE_SLACK = 0.025


def intrinsics_difference(k: np.ndarray, height: int, width: int, trained: np.ndarray,
                          size: tuple[int, int]) -> str:
    """'' when a (height, width) camera with matrix k, centre-cropped to the policy's input,
    sees what it was trained on (within INTRINSICS_TOLERANCE of the input size); else which
    figure differs, e.g. to warn that frames are being warped."""
    got = fitted_intrinsics(k, height, width, size)
    want = np.asarray(trained, dtype=np.float64).reshape(3, 3)
    scale = INTRINSICS_TOLERANCE * max(size)
    for name, (i, j) in (("fx", (0, 0)), ("fy", (1, 1)), ("cx", (0, 2)), ("cy", (1, 2))):
        if abs(got[i, j] - want[i, j]) > scale:
            return (f"camera_info {width}x{height} gives {name} {got[i, j]:.1f} px at the "
                    f"policy's {size[1]}x{size[0]} input, the checkpoint was trained at "
                    f"{want[i, j]:.1f}")
    return ""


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


# frames dropped quietly while their camera_info is on its way (a node that just subscribed
# may discover the camera_info topic a few hundred ms after the image): 1 s at 30 Hz
UNMATCHED_FRAMES = 30


class CameraInput:
    """Camera messages -> the policy's image input: the one way policy_node (from its topics)
    and the evaluation (from the simulated camera's stream) build it. Colour frames, paired
    with the aligned depth frame of the same stamp when the policy has a depth channel, are
    fitted to the network's input: warped from the live camera matrix (set_camera) into the
    trained one when the checkpoint records it, else centre-cropped."""

    def __init__(self, size: tuple[int, int], depth: bool,
                 trained_k: np.ndarray | None = None) -> None:
        self.size = tuple(size)
        self.pairs = FramePairs() if depth else None
        self.trained_k = None if trained_k is None else np.asarray(trained_k, np.float64)
        self._frame: tuple[int, int] | None = None  # (height, width) of the live camera
        self._window: Window | None = None
        self._unmatched = 0  # frames in a row without a camera_info of their size

    def set_camera(self, k: np.ndarray, height: int, width: int) -> str:
        """The live camera's matrix (camera_info). Returns '' or how it differs from the
        trained camera (its frames are warped); ValueError if it cannot cover it."""
        self._frame, self._window = None, None
        window = lens_window(k, height, width, self.trained_k, self.size)
        self._frame, self._window = (int(height), int(width)), window
        return intrinsics_difference(k, height, width, self.trained_k, self.size)

    def add(self, kind: str, stamp_ns: int, array: np.ndarray) -> np.ndarray | None:
        """A "color" (H, W, 3) or "depth" (H, W) mm frame; returns the (h, w, C) input once a
        complete frame is in, else None. ValueError for a frame that cannot be used."""
        if self.trained_k is not None and kind == "color":  # (depth: against its colour)
            if self._frame != tuple(array.shape[:2]):  # its camera_info may follow it
                self._unmatched += 1
                if self._unmatched <= UNMATCHED_FRAMES:
                    return None
                raise ValueError(
                    f"colour frame is {array.shape[1]}x{array.shape[0]}, camera_info says "
                    + (f"{self._frame[1]}x{self._frame[0]}" if self._frame else "nothing yet")
                    + ": a frame cannot be mapped into the trained camera")
            self._unmatched = 0
        window = self._window if self.trained_k is not None else None
        if self.pairs is None:
            if kind != "color":
                raise ValueError(f"this policy takes colour frames only, got {kind}")
            return fit_image(array, self.size, window)
        pair = self.pairs.add(kind, stamp_ns, array)
        return None if pair is None else fit_rgbd(*pair, self.size, window)
