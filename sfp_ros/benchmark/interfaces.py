"""`interfaces`: which command interface at which control rate, over DDS (the evaluation's
loop: the installed policy_node against sim_bridge, scored episodes on unseen seeds).

Per row the shipped camera checkpoint runs reach episodes with policy_node publishing to
the bridge's JTC (its command interface effort or position) or to the forward position
controller, and the table reads what the arm did (/joint_states acceleration and jerk p99:
what the hand feels) and what the FR3 would have refused (the bridge's libfranka-style
checks at the 1 kHz servo on what the hardware executes: on the position interface the
reference's acceleration and jerk, on the effort interface only positions and measured
velocities). Each JTC row runs once per start rule (interpolate_from_desired_state): a new
trajectory starts from the measured joints (false) or from the reference it was following.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

SEED = 97_000  # no training, evaluation or other benchmark run uses 97000-97099


class Row(NamedTuple):
    """policy_node's output, the bridge's trajectory_interface, the control rate (Hz) and the
    JTC's interpolate_from_desired_state."""

    output: str
    interface: str
    rate_hz: float
    from_desired: bool = False


ROWS = tuple(Row("joint_trajectory", interface, rate, from_desired)
             for interface in ("effort", "position") for from_desired in (False, True)
             for rate in (10.0, 100.0)) + (Row("forward_command", "position", 1000.0),)


def interface_runs(logs: Path, episodes: int,
                   rows: tuple[Row, ...] = ROWS) -> list[dict[str, Any]]:
    from sfp_ros.checkpoints import SHIPPED_CHECKPOINT
    from sfp_ros.evaluation.dds import run_dds_episodes, summarize_dds
    from sfp_ros.robot import topics
    out = []
    for output, interface, rate, from_desired in rows:
        tag = f"{output}_{interface}_{rate:g}hz{'_from_desired' if from_desired else ''}"
        results, diagnostics, codes, _ = run_dds_episodes(
            "reach", SHIPPED_CHECKPOINT, episodes, SEED, logs / tag, control_rate=rate,
            bridge_params={"trajectory_interface": interface,
                           "interpolate_from_desired_state": from_desired},
            policy_params={"output": output})
        summary = summarize_dds(results, diagnostics, codes)
        bridge = diagnostics.get(topics.BRIDGE_STATUS, {})
        out.append({"output": output, "interface": interface, "rate_hz": rate,
                    "from_desired": from_desired,
                    "reflex_kinds": {k[len("reflex."):]: int(v) for k, v in bridge.items()
                                     if k.startswith("reflex.") and int(v)},
                    **{k: summary[k] for k in (
                        "episodes", "successes", "success_ci95", "holds", "completion_s_mean",
                        "interval_ms_max", "missed_ticks", "setpoint_jerk_p99",
                        "arm_acceleration_p99", "arm_jerk_p99", "would_be_reflexes",
                        "exit_codes")}})
    return out
