"""Named method variants of the results table: (method, params, target) per name.

Execution-only variants (dp_ddim, sfp_state_lead1) reuse another variant's checkpoint with
other parameters.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Variant:
    """method: policy class; params: its hyperparameters; target: state or action imitation;
    checkpoint_of: the variant whose trained weights this one runs (None: its own);
    exec_params: parameters overridden at load time only."""

    method: str
    target: str
    params: dict[str, Any] = field(default_factory=dict)
    checkpoint_of: str | None = None
    exec_params: dict[str, Any] = field(default_factory=dict)


VARIANTS: dict[str, Variant] = {
    "sfp_state": Variant("sfp", "state"),
    "sfp_action": Variant("sfp", "action"),
    # sfp_state's weights streaming one action ahead (a servo that lags its target a step)
    "sfp_state_lead1": Variant("sfp", "state", checkpoint_of="sfp_state",
                               exec_params={"lead": 1}),
    "sfp_k0": Variant("sfp", "state", {"k": 0.0}),
    "sfp_latent": Variant("sfp", "state", {"latent": True, "sigma0": 0.1, "sigma1": 0.2}),
    "dp_ddpm": Variant("diffusion", "action", {"sampler": "ddpm"}),
    "dp_ddim": Variant("diffusion", "action", checkpoint_of="dp_ddpm",
                       exec_params={"sampler": "ddim"}),
    "flow_chunk": Variant("flow_chunk", "action"),
    "regression": Variant("regression", "action"),
}


def variant(name: str) -> Variant:
    if name not in VARIANTS:
        raise ValueError(f"unknown method variant {name!r}; choose one of {sorted(VARIANTS)}")
    return VARIANTS[name]


def trained_variants(names: list[str]) -> list[str]:
    """The variants whose checkpoints must be trained to run ``names``."""
    out: list[str] = []
    for name in names:
        own = variant(name).checkpoint_of or name
        if own not in out:
            out.append(own)
    return out
