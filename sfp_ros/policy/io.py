"""Build policies by method name, and save / load them as checkpoints with robot metadata.

The checkpoint holds the policy config, the EMA weights, both normalisers and a ``robot``
record (joint names, control rate, observation layout) that a node checks before it moves
anything.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from sfp_ros.core.checkpoint import (CheckpointError, load_checkpoint, load_module_state,
                                     save_checkpoint)
from sfp_ros.core.normalizer import MinMaxNormalizer
from sfp_ros.policy.base import Policy, PolicyConfig
from sfp_ros.robot.checkpoint_meta import CheckpointMeta

# imported when a checkpoint of that method is built: an SFP node never loads diffusers
# (seconds of import, torch._dynamo included)
POLICIES: dict[str, tuple[str, str]] = {
    "sfp": ("sfp_ros.policy.sfp", "StreamingFlowPolicy"),
    "diffusion": ("sfp_ros.policy.diffusion", "DiffusionPolicy"),
    "flow_chunk": ("sfp_ros.policy.chunk_flow", "FlowChunkPolicy"),
    "regression": ("sfp_ros.policy.regression", "RegressionPolicy"),
}


def build_policy(config: PolicyConfig, obs_normalizer: MinMaxNormalizer,
                 action_normalizer: MinMaxNormalizer) -> Policy:
    if config.method not in POLICIES:
        raise ValueError(f"unknown method {config.method!r}; one of {sorted(POLICIES)}")
    module, name = POLICIES[config.method]
    policy_class = getattr(importlib.import_module(module), name)
    return policy_class(config, obs_normalizer, action_normalizer)


@dataclass(frozen=True)
class LoadedPolicy:
    """policy (eval mode), the checkpoint's typed contract (meta) and its metadata as
    stored (robot, dataset, task, training sections)."""

    policy: Policy
    meta: CheckpointMeta
    metadata: dict[str, Any]


def save_policy(path: str | Path, policy: Policy, metadata: dict[str, Any]) -> Path:
    """The policy with its contract (CheckpointMeta.to_dict() + training), checked first: a
    checkpoint no one could load is never written."""
    config = {"policy": policy.config.to_dict(), **metadata}
    CheckpointMeta.from_dict(config)
    sections = {
        "model": policy.state_dict(),
        "obs_normalizer": policy.obs_normalizer.state_dict(),
        "action_normalizer": policy.action_normalizer.state_dict(),
    }
    return save_checkpoint(path, config, sections)


def read_meta(path: str | Path) -> CheckpointMeta:
    """A checkpoint's contract alone (no network is built)."""
    try:
        return CheckpointMeta.from_dict(load_checkpoint(path).config)
    except ValueError as error:
        raise CheckpointError(f"{path}: {error}") from error


def load_policy(path: str | Path, device: str | torch.device = "cpu",
                params: dict[str, Any] | None = None) -> LoadedPolicy:
    """Load a policy; ``params`` overrides execution parameters (e.g. sampler="ddim")."""
    checkpoint = load_checkpoint(path)
    config_dict = dict(checkpoint.config)
    try:
        policy_dict = dict(config_dict.pop("policy"))
        policy_dict["params"] = {**policy_dict.get("params", {}), **(params or {})}
        config = PolicyConfig.from_dict(policy_dict)
        obs_norm = MinMaxNormalizer.from_state_dict(checkpoint.section("obs_normalizer"))
        act_norm = MinMaxNormalizer.from_state_dict(checkpoint.section("action_normalizer"))
        policy = build_policy(config, obs_norm, act_norm)
    except (KeyError, TypeError, ValueError) as error:
        raise CheckpointError(f"{path}: invalid policy config: {error}") from error
    try:
        meta = CheckpointMeta.from_dict({**config_dict, "policy": policy_dict})
    except ValueError as error:
        raise CheckpointError(f"{path}: {error}") from error
    load_module_state(policy, checkpoint.section("model"), f"{path} model")
    policy.to(device).eval()
    return LoadedPolicy(policy=policy, meta=meta, metadata=config_dict)
