"""Image training throughput on Push-T (the paper's image benchmark), side by side in one run.

Where a step's time goes (the batch's data path, the image encoder's forward, the rest of
the forward, backward + optimiser + EMA), for SFP and DP-DDPM at the recipe of
scripts/benchmark_pusht.sh (batch 64, 96x96 frames, random shift 4), at one thread, at both
of this machine's cores, at one thread with the encoders compiled (train --compile), and as
two torchrun (DDP, gloo) processes of one thread each: the steps per second each way, and
the epochs an hour that makes. Needs Diffusion Policy's
Push-T store (../shared/data/pusht, or PUSHT_DATA).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

DATA = Path(os.environ.get("PUSHT_DATA", "../shared/data/pusht/pusht_cchi_v7_replay.zarr"))
RECIPE = {"image": True, "features": False, "image_shift": 4, "batch_size": 64,
          "tensorboard": False, "val_every": 0}


def _config(out: Path, variant: str, steps: int, compile: bool = False):
    from sfp_ros.policy.train import TrainConfig
    return TrainConfig(data=str(DATA), out=str(out), variant=variant, steps=steps,
                       compile=compile, **RECIPE)


def phases(variant: str, steps: int, threads: int, compile: bool = False) -> dict[str, Any]:
    """ms a step per phase, in this process at ``threads`` threads (after 3 warm-up steps;
    compile: train --compile's encoders)."""
    from sfp_ros.policy.train import build_run
    torch.set_num_threads(threads)
    with tempfile.TemporaryDirectory() as out:
        run = build_run(_config(Path(out), variant, steps, compile))
        timers: dict[str, list[float]] = {"data": [], "encoder": [], "forward": [],
                                          "backward": []}
        encoder = run.policy.encoder
        for step in range(steps + 3):
            t0 = time.perf_counter()
            index = torch.randint(len(run.data), (RECIPE["batch_size"],),
                                  generator=run.sampler)
            batch = run.data.batch(index).to(run.device)
            t1 = time.perf_counter()
            with torch.no_grad():  # the encoder alone, as the forward below runs it
                encoder(run.policy.obs_normalizer.normalize(batch.obs_state), batch.image)
            t2 = time.perf_counter()
            loss, _ = run.model(batch)
            t3 = time.perf_counter()
            run.precision.step(loss, run.optimizer)
            run.schedule.step()
            run.ema.update_parameters(run.policy)
            t4 = time.perf_counter()
            if step >= 3:
                for name, dt in zip(timers, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
                    timers[name].append(dt * 1e3)
    ms = {name: float(np.median(values)) for name, values in timers.items()}
    step_ms = ms["data"] + ms["forward"] + ms["backward"]  # the encoder runs inside forward
    return {"variant": variant, "threads": threads, "compile": compile, "ms": ms,
            "step_ms": step_ms, "steps_per_s": 1e3 / step_ms, "windows": len(run.data)}


def torchrun_throughput(variant: str, steps: int, processes: int) -> dict[str, Any]:
    """Steps per second of `train` itself under torchrun (DDP over gloo, one thread a
    process, the batch split between them), from the run's own training time."""
    from sfp_ros.policy.io import read_meta
    with tempfile.TemporaryDirectory() as out:
        args = [sys.executable, "-m", "torch.distributed.run", f"--nproc_per_node={processes}",
                "--standalone", "-m", "sfp_ros.policy.train", "--data", str(DATA),
                "--out", out, "--variant", variant, "--steps", str(steps)]
        for name, value in RECIPE.items():
            args += [f"--{name.replace('_', '-')}", str(value).lower()]
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        subprocess.run(args, check=True, env=env, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE)
        seconds = read_meta(Path(out) / "policy.safetensors").train_seconds
    return {"variant": variant, "processes": processes, "steps": steps,
            "steps_per_s": steps / seconds}


def training_runs(steps: int) -> dict[str, Any]:
    """Both methods at 1 thread, 2 threads and 2 torchrun processes, and epochs an hour."""
    if not DATA.exists():
        return {"skipped": f"no Push-T store at {DATA} (set PUSHT_DATA)"}
    rows = []
    for variant in ("sfp_action", "dp_ddpm"):
        single, both = phases(variant, steps, 1), phases(variant, steps, 2)
        compiled = phases(variant, steps, 1, compile=True)
        ddp = torchrun_throughput(variant, steps, 2)
        rows.append({"variant": variant, "one_thread": single, "two_threads": both,
                     "compiled": compiled, "torchrun_2": ddp, "windows": single["windows"],
                     "speedup_two_threads": both["steps_per_s"] / single["steps_per_s"],
                     "speedup_torchrun_2": ddp["steps_per_s"] / single["steps_per_s"]})
    torch.set_num_threads(1)
    return {"rows": rows, "batch_size": RECIPE["batch_size"], "steps": steps,
            "data": "Push-T image (96x96, Diffusion Policy's 206 demonstrations)"}
