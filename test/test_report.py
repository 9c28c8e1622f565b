"""The results table's comparison rows: each method against SFP of the same run."""
from sfp_ros.evaluation.report import VERSUS, markdown, versus


def _row(variant: str, folder: str, hz: float, scale: float) -> dict:
    name = "dp_ddpm" if variant.startswith("dp_ddim") else variant.split()[0]
    return {"task": "reach", "variant": variant, "transport": "dds", "control_hz": hz,
            "checkpoint": f"{folder}/{name}/policy.safetensors", "observation": "camera",
            "episodes": 50, "successes": 50, "success_rate": 1.0, "success_ci95": [0.93, 1.0],
            "first_action_ms_p50": 10.0 * scale, "action_ms_p50": 1.0, "action_ms_p99": 2.0,
            "forwards_per_chunk": 8, "train_seconds": 1.0, "completion_s_mean": 2.0 * scale,
            "interval_ms_max": 20.0 * scale, "missed_ticks": 0, "holds": 0,
            "setpoint_jerk_p99": 1.0, "arm_acceleration_p99": 5.0 * scale,
            "arm_jerk_p99": 100.0 * scale}


def test_each_method_is_divided_by_sfp_of_its_own_run_and_rate():
    rows = [_row("sfp_state over DDS", "runs_a", 10, 1.0),
            _row("dp_ddpm over DDS", "runs_a", 10, 3.0),
            _row("dp_ddim over DDS", "runs_a", 10, 2.0),
            _row("sfp_state over DDS", "runs_a", 100, 2.0),  # another rate: its own base
            _row("dp_ddpm over DDS", "runs_a", 100, 3.0),
            _row("dp_ddpm over DDS", "runs_b", 10, 7.0)]  # no SFP in its run: no ratio
    ratios = {(r["variant"], r["control_hz"]): r for r in versus(rows)}
    assert set(ratios) == {("dp_ddpm over DDS", 10), ("dp_ddim over DDS", 10),
                           ("dp_ddpm over DDS", 100)}
    for key in VERSUS:
        assert abs(ratios[("dp_ddpm over DDS", 10)][key] - 3.0) < 1e-12
        assert abs(ratios[("dp_ddim over DDS", 10)][key] - 2.0) < 1e-12
        assert abs(ratios[("dp_ddpm over DDS", 100)][key] - 1.5) < 1e-12
    table = markdown(rows, "## t")
    assert "| reach | dp_ddpm over DDS | 10 Hz | 3.00x | 3.00x |" in table
