"""The benchmark command runs and reports; behaviour it measures that does not depend on
timing is checked here (figures themselves live in docs/performance.md, never in tests)."""
import json

from sfp_ros.benchmark.run import main


def test_the_benchmark_writes_markdown_and_json_and_substepping_is_smoother(tmp_path):
    out = tmp_path / "performance"
    assert main(["--sections", "latency,smoothness", "--quick", "--out", str(out)]) == 0
    results = json.loads(out.with_suffix(".json").read_text())
    text = out.with_suffix(".md").read_text()
    assert "## The forward (the floor)" in text and "## Smoothness" in text
    methods = results["latency"]["image"]["methods"]
    assert [methods[m]["forwards_per_chunk"] for m in
            ("sfp", "dp_ddpm100", "dp_ddim10", "flow_chunk10", "regression")] == [8, 100, 10,
                                                                                  10, 1]
    assert results["latency"]["floor"]["streaming_step_vs_eager_max_abs_error"] < 1e-5
    at_servo = {row["rate_hz"]: row for row in results["smoothness"]}[1000.0]
    # the 1 kHz sub-stepped stream is what the servo executes: no kinks every 100 ms
    assert at_servo["substepped"]["reflexes"] < at_servo["interpolated"]["reflexes"]
    assert at_servo["substepped"]["servo_acceleration_max"] < \
        at_servo["interpolated"]["servo_acceleration_max"]
    assert at_servo["substepped"]["jerk_max"] <= 0.8 * 5000 + 1e-6  # the filter's jerk cap
    assert at_servo["substepped"]["episodes_reaching_goal"] == 3


def test_a_merged_run_replaces_its_sections_and_says_which_run_made_the_others(tmp_path):
    from sfp_ros.benchmark.markdown import markdown
    from sfp_ros.benchmark.run import merged
    earlier = {"machine": {"cpu": "c", "cores": 2, "python": "3", "torch": "t",
                           "torch_threads": 1, "numpy": "n", "mujoco": "m"},
               "command": "performance", "date": "2026-01-01",
               "startup": {"exec_to_active_s": [1.0], "exec_to_first_setpoint_s": [2.0],
                           "exec_to_active_s_median": 1.0},
               "bridge": [{"size": "96x96", "real_time_factor": 1.0, "frames_per_s": 15.0,
                           "frames_rendered": 10, "frames_dropped": 0, "render_ms_p50": 1.0,
                           "frame_stamps_matching_a_physics_step": 1.0}]}
    now = {**earlier, "command": "performance --sections startup", "date": "2026-02-02",
           "startup": {**earlier["startup"], "exec_to_active_s_median": 0.5},
           "made": {"startup": {"command": "performance --sections startup",
                                "date": "2026-02-02"}}}
    now.pop("bridge")
    out = merged(earlier, now)
    assert out["startup"]["exec_to_active_s_median"] == 0.5 and out["bridge"] == \
        earlier["bridge"]
    assert out["made"]["bridge"] == {"command": "performance", "date": "2026-01-01"}
    text = markdown(out)
    assert "(This section: `performance` on 2026-01-01.)" in text
    assert text.count("(This section:") == 1  # the startup section is the latest run's
    assert "Median exec -> active 0.50 s" in text


def test_the_training_section_times_each_phase_of_a_real_image_step(monkeypatch):
    """Two steps of SFP's image training on a small Push-T slice: every phase is timed, the
    step is their sum, and the table renders from it."""
    import pytest
    from sfp_ros.benchmark import training
    from sfp_ros.benchmark.markdown import _training
    if not training.DATA.exists():
        pytest.skip(f"Push-T demonstrations not at {training.DATA}")
    monkeypatch.setitem(training.RECIPE, "episodes", 8)  # a slice of the store
    monkeypatch.setitem(training.RECIPE, "val_episodes", 1)
    row = training.phases("sfp_action", 2, 1)
    ms = row["ms"]
    assert all(ms[k] > 0 for k in ("data", "encoder", "forward", "backward"))
    assert row["step_ms"] == ms["data"] + ms["forward"] + ms["backward"]
    # no timing comparison: encoder (timed alone) < forward read 159.7 > 156.1 ms in a
    # fresh-clone CI run of session 19; the benchmark reports the ratio, a test cannot
    assert 100 < row["windows"] < 2000
    section = {"rows": [{"variant": "sfp_action", "one_thread": row, "two_threads": row,
                         "torchrun_2": {"steps_per_s": row["steps_per_s"]},
                         "windows": row["windows"], "speedup_torchrun_2": 1.0}],
               "batch_size": 64, "steps": 2, "data": "Push-T"}
    text = "\n".join(_training({"training": section}))
    assert "| sfp_action | 1 thread |" in text and "torchrun, 2 processes" in text


def test_repeated_node_runs_and_the_camera_boundaries_render():
    from sfp_ros.benchmark.markdown import _camera_ticks, _nodes
    run = {"rate_hz": 1000.0, "setpoints": 9990, "published_fraction": 0.999, "missed": 10,
           "missed_fraction": 0.001, "jitter_ms_p50": 0.05, "jitter_ms_p99": 0.5,
           "interval_ms_max": 4.2, "bridge_reflexes": "0",
           "node": {"tick_ms_p50": "0.4", "tick_ms_p99": "0.7", "missed_ticks": "12",
                    "tick_late_ms_p99": "0.6"}}
    row = {**run, "runs": [{"published_fraction": 0.999, "interval_ms_max": 4.2},
                           {"published_fraction": 0.991, "interval_ms_max": 7.5}]}
    text = "\n".join(_nodes({"nodes": [row]}))
    assert "| 99.90%, 4.2 ms; 99.10%, 7.5 ms |" in text and "median of its runs" in text
    assert "| one run |" in "\n".join(_nodes({"nodes": [run]}))
    ticks = {"late_plan": "continue", "boundaries": 12, "late_plan_ticks": 40,
             "boundary_tick": {"p50": 0.4, "p99": 1.2, "max": 1.3}, "tick": {"p99": 0.5},
             "missed": 3}
    assert "| continue | 12 | 40 | 0.400 | 1.200 | 1.300 | 0.500 | 3 |" in \
        "\n".join(_camera_ticks([ticks]))
