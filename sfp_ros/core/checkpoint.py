"""Checkpoints as JSON config + named tensors in one safetensors file (nothing pickled).

Pickled checkpoints execute code on load and break when classes move; a config dict plus
tensors can be inspected, diffed and validated against the robot before anything runs.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from safetensors import safe_open
from safetensors.torch import save_file
from torch import Tensor, nn

FORMAT = "sfp_ros.checkpoint.v1"


class CheckpointError(ValueError):
    """A checkpoint file is unreadable or does not match what loads it."""


@dataclass(frozen=True)
class Checkpoint:
    """Attributes:
        config: JSON-serialisable configuration (method, shapes, robot metadata).
        tensors: flat name -> tensor mapping, sections separated by prefixes like ``model.``.
    """

    config: dict[str, Any]
    tensors: dict[str, Tensor]

    def section(self, prefix: str) -> dict[str, Tensor]:
        """Tensors under ``prefix.`` with the prefix removed."""
        head = prefix + "."
        return {k[len(head):]: v for k, v in self.tensors.items() if k.startswith(head)}


def save_checkpoint(
    path: str | Path, config: Mapping[str, Any], sections: Mapping[str, Mapping[str, Tensor]]
) -> Path:
    """Write config + tensor sections; written to a temporary name, then renamed atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tensors = {
        f"{name}.{key}": value.detach().cpu().contiguous()
        for name, section in sections.items()
        for key, value in section.items()
    }
    metadata = {"format": FORMAT, "config": json.dumps(config, sort_keys=True)}
    tmp = path.with_name(path.name + ".tmp")
    save_file(tensors, str(tmp), metadata=metadata)
    os.chmod(tmp, 0o644)  # safetensors creates 0600 files; checkpoints are shared artefacts
    tmp.replace(path)
    return path


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint; raises CheckpointError with the cause for any bad file."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        with safe_open(str(path), framework="pt") as handle:
            metadata = handle.metadata() or {}
            tensors = {key: handle.get_tensor(key) for key in handle.keys()}
    except Exception as error:  # safetensors raises several unrelated types for bad files
        raise CheckpointError(f"cannot read checkpoint {path}: {error}") from error
    if metadata.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not an {FORMAT} file (format={metadata.get('format')})")
    try:
        config = json.loads(metadata["config"])
    except (KeyError, json.JSONDecodeError) as error:
        raise CheckpointError(f"{path} has no valid config: {error}") from error
    return Checkpoint(config=config, tensors=tensors)


def load_module_state(module: nn.Module, tensors: Mapping[str, Tensor], what: str) -> None:
    """Load tensors into module after checking names and shapes match exactly."""
    expected = module.state_dict()
    missing = sorted(set(expected) - set(tensors))
    unexpected = sorted(set(tensors) - set(expected))
    if missing or unexpected:
        raise CheckpointError(
            f"{what}: missing tensors {missing[:5]}, unexpected {unexpected[:5]}"
        )
    for key, value in expected.items():
        if tuple(tensors[key].shape) != tuple(value.shape):
            raise CheckpointError(
                f"{what}: tensor {key} has shape {tuple(tensors[key].shape)}, "
                f"model expects {tuple(value.shape)}"
            )
    module.load_state_dict(dict(tensors), strict=True)
