"""Section `latency`: the bare forward (the floor), then time to first action and per action
of every method on one backbone, for state and image observations (random weights: the cost
of a forward does not depend on its values)."""
from __future__ import annotations

import time
from typing import Any

import torch

from sfp_ros.benchmark.common import busy, ms, shipped, timed


def forward_floor(repeats: int) -> dict[str, Any]:
    """One forward of the shipped 256-wide 3-block FiLM network at batch 1: eager torch,
    and the streaming step as it runs (FiLM precomputed per chunk, numpy state path); a
    plain 3x512 MLP for scale."""
    net = shipped().policy.net
    cond = torch.randn(1, net.config.cond_dim)
    x, t = torch.randn(1, net.config.state_dim), torch.full((1,), 0.25)
    times = torch.arange(80) / 160.0
    plain = torch.nn.Sequential(torch.nn.Linear(8, 512), torch.nn.ReLU(),
                                torch.nn.Linear(512, 512), torch.nn.ReLU(),
                                torch.nn.Linear(512, 8))
    with torch.inference_mode():
        step = net.prepare_chunk(times, cond, torch.float32)
        eager = timed(lambda: net(x, t, cond), repeats)
        fast = timed(lambda: step(x, 40), repeats)
        mlp = timed(lambda: plain(x), repeats)
        spaced = []
        for _ in range(max(50, repeats // 10)):
            busy(0.01)  # as between two 100 Hz ticks
            start = time.perf_counter()
            step(x, 40)
            spaced.append(time.perf_counter() - start)
        error = float((step(x, 40) - net(x, times[40:41], cond)).abs().max())
    return {"eager_forward": ms(eager), "streaming_step": ms(fast), "plain_mlp_3x512": ms(mlp),
            "streaming_step_10ms_apart": ms(spaced),
            "streaming_step_vs_eager_max_abs_error": error}


METHODS = (("sfp", "sfp", {}), ("dp_ddpm100", "diffusion", {"sampler": "ddpm"}),
           ("dp_ddim10", "diffusion", {"sampler": "ddim"}), ("flow_chunk10", "flow_chunk", {}),
           ("regression", "regression", {}))


def method_latency(image: bool, repeats: int) -> dict[str, Any]:
    """Time to first action (begin_chunk + next_action) and per action (boundaries
    included) of every method on the same backbone."""
    from sfp_ros.core.normalizer import MinMaxNormalizer
    from sfp_ros.policy.base import PolicyConfig
    from sfp_ros.policy.encoders import EncoderConfig
    from sfp_ros.policy.io import build_policy
    obs_dim = 8 if image else 11  # joints + gripper (+ the reach goal for state policies)
    shape = (4, 96, 96) if image else None  # colour + depth, as the shipped camera policy
    obs = torch.zeros(1, 2, obs_dim)
    frames = torch.zeros((1, 2, *shape), dtype=torch.uint8) if image else None
    start = torch.zeros(1, 8)
    rows = {}
    for name, method, params in METHODS:
        torch.manual_seed(0)
        config = PolicyConfig(method=method, action_dim=8,
                              encoder=EncoderConfig(obs_dim=obs_dim, obs_horizon=2,
                                                    image_shape=shape), params=params)
        policy = build_policy(config, MinMaxNormalizer(-torch.ones(obs_dim), torch.ones(obs_dim)),
                              MinMaxNormalizer(-torch.ones(8), torch.ones(8))).eval()
        policy.reset(0)

        def first():
            policy.clear_chunk()
            policy.begin_chunk(obs, frames, start)
            policy.next_action()

        def action():
            if policy.chunk_done:
                policy.begin_chunk(obs, frames, start)
            policy.next_action()
        n = max(5, repeats // (20 if method == "diffusion" else 1))
        with torch.inference_mode():
            rows[name] = {"first_action": ms(timed(first, n, warmup=3)),
                          "per_action": ms(timed(action, max(n, 8 * 10), warmup=8)),
                          "forwards_per_chunk": policy.forwards_per_chunk()}
    sfp = rows["sfp"]["first_action"]["p50"]
    ratios = {f"sfp_first_action_vs_{name}": rows[name]["first_action"]["p50"] / sfp
              for name in ("dp_ddpm100", "dp_ddim10", "flow_chunk10")}
    return {"methods": rows, "ratios": ratios}
