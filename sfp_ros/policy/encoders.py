"""Observation encoders shared by every method: a state MLP and a small image CNN.

The image CNN follows robomimic's recipe (a ResNet-style block with GroupNorm instead of
BatchNorm, then spatial-softmax keypoints) at a size a CPU trains and runs in ~0.8 ms a frame;
torchvision is not usable with this torch build, so it is written here. With an aligned depth
channel each keypoint also reports the depth at its position: image position + depth locate
a point in 3D (a floating goal's height is otherwise only in its shadow). Several cameras
(an external one and a wrist camera) come as one image with their channels side by side, in
the checkpoint's camera order; each camera has its own CNN, as Diffusion Policy gives each
view its own ResNet.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from sfp_ros.core.horizons import OBS_HORIZON


@dataclass(frozen=True)
class EncoderConfig:
    """Attributes:
        obs_dim: low-dimensional observation size S per step.
        obs_horizon: number of stacked observations H.
        state_embed_dim: output size of the state MLP.
        image_shape: (C, h, w) image per step: C = cameras x (3 colour, or 4 colour + depth
            channel: sfp_ros.robot.camera.fit_rgbd); None for state-only policies.
        cameras: how many cameras the image's channels hold (each its own CNN).
        image_channels: channels of the two CNN stages.
        num_keypoints: spatial-softmax keypoints per image.
        image_embed_dim: output size per image.
        image_shift: training augmentation: each image is shifted by up to this many pixels
            (replicate-padded, randomly re-cropped, as DrQ), so a policy cannot key on exact
            pixel positions; 0 disables it. Never applied at execution (eval mode).
    """

    obs_dim: int
    obs_horizon: int = OBS_HORIZON
    state_embed_dim: int = 128
    image_shape: tuple[int, int, int] | None = None
    image_channels: tuple[int, int] = (16, 32)
    num_keypoints: int = 16
    image_embed_dim: int = 64
    image_shift: int = 0
    cameras: int = 1

    def __post_init__(self) -> None:
        if self.image_shift < 0:
            raise ValueError(f"image_shift must be >= 0, got {self.image_shift}")
        if self.obs_dim < 1 or self.obs_horizon < 1:
            raise ValueError("obs_dim and obs_horizon must be >= 1")
        if self.cameras < 1:
            raise ValueError(f"cameras must be >= 1, got {self.cameras}")
        if self.image_shape is not None:
            object.__setattr__(self, "image_shape", tuple(self.image_shape))
            if len(self.image_shape) != 3 or self.image_shape[0] % self.cameras or \
                    self.image_shape[0] // self.cameras not in (3, 4):
                raise ValueError(f"image_shape must be (cameras x 3, h, w) colour or "
                                 f"(cameras x 4, h, w) colour + depth, got {self.image_shape}"
                                 f" for {self.cameras} camera(s)")
        object.__setattr__(self, "image_channels", tuple(self.image_channels))

    @property
    def camera_channels(self) -> int:
        """Channels of one camera's image (3 or 4)."""
        return self.image_shape[0] // self.cameras

    @property
    def frame_embed_dim(self) -> int:
        """Embedding of one observation step's images (every camera's)."""
        return self.cameras * self.image_embed_dim

    @property
    def cond_dim(self) -> int:
        image = self.obs_horizon * self.frame_embed_dim if self.image_shape else 0
        return self.state_embed_dim + image


class ResidualBlock(nn.Module):
    def __init__(self, channels: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(channels, channels, 3, padding=1, bias=False)
        self.norm1 = nn.GroupNorm(8, channels)
        self.conv2 = nn.Conv2d(channels, channels, 3, padding=1, bias=False)
        self.norm2 = nn.GroupNorm(8, channels)

    def forward(self, x: Tensor) -> Tensor:
        y = F.relu(self.norm1(self.conv1(x)))
        return F.relu(x + self.norm2(self.conv2(y)))


class SpatialSoftmax(nn.Module):
    """(B, C, h, w) -> (B, 2K): expected image coordinates in [-1, 1] of K attention maps;
    with a (B, 1, H, W) value map (any size), (B, 3K): the value at each keypoint too,
    sampled bilinearly there (not averaged under the attention, which would mix a small
    object's depth with the background around it)."""

    def __init__(self, channels: int, num_keypoints: int) -> None:
        super().__init__()
        self.keypoints = nn.Conv2d(channels, num_keypoints, 1)

    def forward(self, x: Tensor, values: Tensor | None = None) -> Tensor:
        maps = self.keypoints(x)
        b, k, h, w = maps.shape
        attention = torch.softmax(maps.reshape(b, k, h * w), dim=-1).reshape(b, k, h, w)
        ys = torch.linspace(-1.0, 1.0, h, device=x.device, dtype=x.dtype)
        xs = torch.linspace(-1.0, 1.0, w, device=x.device, dtype=x.dtype)
        ex = (attention.sum(dim=2) * xs).sum(dim=-1)
        ey = (attention.sum(dim=3) * ys).sum(dim=-1)
        parts = [ex, ey]
        if values is not None:
            grid = torch.stack([ex, ey], dim=-1).unsqueeze(2)  # (B, K, 1, 2) as (x, y)
            parts.append(F.grid_sample(values, grid, align_corners=True).reshape(b, k))
        return torch.cat(parts, dim=-1)


class ImageEncoder(nn.Module):
    """(B, C, h, w) uint8 of one camera -> (B, image_embed_dim)."""

    def __init__(self, config: EncoderConfig) -> None:
        super().__init__()
        c1, c2 = config.image_channels
        channels = config.camera_channels
        self.net = nn.Sequential(
            nn.Conv2d(channels, c1, 5, stride=2, padding=2, bias=False), nn.GroupNorm(8, c1),
            nn.ReLU(),
            nn.Conv2d(c1, c2, 3, stride=2, padding=1, bias=False), nn.GroupNorm(8, c2), nn.ReLU(),
            ResidualBlock(c2),
        )
        self.pool = SpatialSoftmax(c2, config.num_keypoints)
        self.depth = channels == 4
        outputs = (3 if self.depth else 2) * config.num_keypoints
        self.out = nn.Linear(outputs, config.image_embed_dim)
        self.shift = config.image_shift

    def forward(self, image: Tensor) -> Tensor:
        x = image.float() * (2.0 / 255.0) - 1.0
        if self.training and self.shift:
            x = random_shift(x, self.shift)
        return self.out(self.pool(self.net(x), x[:, 3:] if self.depth else None))


def random_shift(x: Tensor, pad: int) -> Tensor:
    """(B, C, h, w) -> the same size, each image moved by up to ``pad`` pixels each way."""
    b, _, h, w = x.shape
    padded = F.pad(x, (pad, pad, pad, pad), mode="replicate")
    offsets = torch.randint(0, 2 * pad + 1, (b, 2), device=x.device).tolist()
    return torch.stack([padded[i, :, dy:dy + h, dx:dx + w]
                        for i, (dy, dx) in enumerate(offsets)])


class ObservationEncoder(nn.Module):
    """Normalised obs_state (B, H, S) [+ images (B, H, C, h, w), the cameras' channels side
    by side] -> conditioning (B, C)."""

    def __init__(self, config: EncoderConfig) -> None:
        super().__init__()
        self.config = config
        self.state = nn.Sequential(
            nn.Linear(config.obs_horizon * config.obs_dim, 256), nn.Mish(),
            nn.Linear(256, config.state_embed_dim),
        )
        self.image = ImageEncoder(config) if config.image_shape else None  # the first camera
        self.other_cameras = nn.ModuleList(
            [ImageEncoder(config) for _ in range(config.cameras - 1)] if config.image_shape
            else [])

    def forward(self, obs_state: Tensor, image: Tensor | None = None) -> Tensor:
        c = self.config
        if obs_state.shape[1:] != (c.obs_horizon, c.obs_dim):
            raise ValueError(f"expected obs_state (B, {c.obs_horizon}, {c.obs_dim}), "
                             f"got {tuple(obs_state.shape)}")
        parts = [self.state(obs_state.flatten(1))]
        if self.image is not None:
            if image is None or tuple(image.shape[1:]) != (c.obs_horizon,) + c.image_shape:
                got = None if image is None else tuple(image.shape)
                raise ValueError(f"expected image (B, {c.obs_horizon}, *{c.image_shape}), "
                                 f"got {got}")
            frames = image.flatten(0, 1)  # (B H, C, h, w)
            channels = c.camera_channels
            embeddings = [encoder(frames[:, i * channels:(i + 1) * channels])
                          for i, encoder in enumerate([self.image, *self.other_cameras])]
            parts.append(torch.cat(embeddings, dim=-1).reshape(obs_state.shape[0], -1))
        return torch.cat(parts, dim=-1)

    def frame_embeddings(self, cond: Tensor) -> Tensor:
        """The image part of forward()'s conditioning (B, C) as (B, H, frame_embed_dim)."""
        c = self.config
        return cond[:, c.state_embed_dim:].reshape(cond.shape[0], c.obs_horizon,
                                                   c.frame_embed_dim)
