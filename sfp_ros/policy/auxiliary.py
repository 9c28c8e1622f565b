"""Training-only auxiliary target: each frame's image embedding regresses where the task is.

Camera policies on pick_lift and bimodal learned to ignore the image: the joint states explain
most of the flow loss (the arm's own motion tells where it is heading), so the gradient that
would teach the encoder to find a 4 px cube is tiny, and the policies went to the mean cube
position every time. A linear head on the frame embedding regressing where the task is gives
the encoder that gradient directly: the demonstration's keypoint, which any recording holds
(DatasetConfig.aux_target "keypoint"), or the simulator's object pose ("task_features").
The head is dropped at save time: the policy's inputs stay the camera and the joints.
"""
from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from sfp_ros.core.normalizer import MinMaxNormalizer
from sfp_ros.policy.base import Policy
from sfp_ros.policy.dataset import Batch


class FeatureAuxiliary(nn.Module):
    """policy loss + weight * MSE(head(frame embedding), normalised task features)."""

    def __init__(self, policy: Policy, normalizer: MinMaxNormalizer, weight: float) -> None:
        super().__init__()
        encoder = policy.config.encoder
        if encoder.image_shape is None:
            raise ValueError("the auxiliary feature target needs an image policy")
        if not weight > 0:
            raise ValueError(f"aux weight must be > 0, got {weight}")
        self.policy = policy
        self.normalizer = normalizer
        self.head = nn.Linear(encoder.frame_embed_dim, normalizer.dim)
        self.weight = weight

    def frame_predictions(self, batch: Batch) -> tuple[Tensor, Tensor]:
        """(conditioning (B, C), normalised feature predictions (B, H, F))."""
        cond = self.policy.encode(batch.obs_state, batch.image)
        return cond, self.head(self.policy.encoder.frame_embeddings(cond))

    def forward(self, batch: Batch) -> tuple[Tensor, dict[str, Tensor]]:
        """(policy loss + weight * auxiliary loss, both parts detached: "policy", "aux")."""
        if batch.aux is None:
            raise ValueError("the batch has no auxiliary target (DatasetConfig.aux_target)")
        cond, predicted = self.frame_predictions(batch)
        loss = self.policy.loss(cond, self.policy.action_normalizer.normalize(batch.trajectory))
        aux = F.mse_loss(predicted, self.normalizer.normalize(batch.aux))
        return loss + self.weight * aux, {"policy": loss.detach(), "aux": aux.detach()}

    @torch.no_grad()
    def feature_rmse(self, batch: Batch) -> list[float]:
        """Root-mean-square error per feature in recorded units (e.g. metres of a cube's
        position): how well the images locate the object."""
        predicted = self.normalizer.unnormalize(self.frame_predictions(batch)[1])
        return torch.sqrt(((predicted - batch.aux) ** 2).flatten(0, 1).mean(0)).tolist()
