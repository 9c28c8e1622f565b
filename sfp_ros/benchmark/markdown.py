"""The benchmark's results (data) -> docs/performance.md (tables)."""
from __future__ import annotations

import math
from typing import Any


def _f(value: float, digits: int = 3) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:.{digits}f}"


def _latency(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    f = results["latency"]["floor"]
    lines += ["## The forward (the floor)", "",
              "| what | p50 | p99 |", "|---|---|---|"]
    for key, label in (("eager_forward", "shipped network, eager torch forward"),
                       ("streaming_step", "shipped network, streaming step (FiLM per "
                                          "chunk, numpy state path)"),
                       ("streaming_step_10ms_apart", "the same step, 10 ms apart (busy "
                                                     "in between, as between ticks)"),
                       ("plain_mlp_3x512", "plain 3x512 MLP, eager torch")):
        if key not in f:
            continue
        lines.append(f"| {label} | {_f(f[key]['p50'])} | {_f(f[key]['p99'])} |")
    lines += ["", f"Streaming step vs eager forward, max abs difference: "
              f"{f['streaming_step_vs_eager_max_abs_error']:.1e}.", ""]
    for obs in ("state", "image"):
        r = results["latency"][obs]
        lines += [f"### Methods, {obs} observations (same backbone)", "",
                  "| method | forwards / chunk | first action p50 | p99 | per action p50 "
                  "| p99 |", "|---|---|---|---|---|---|"]
        for name, row in r["methods"].items():
            lines.append(f"| {name} | {row['forwards_per_chunk']} | "
                         f"{_f(row['first_action']['p50'])} | "
                         f"{_f(row['first_action']['p99'])} | "
                         f"{_f(row['per_action']['p50'])} | {_f(row['per_action']['p99'])} |")
        lines += ["", "Time to first action, other method / SFP: " + ", ".join(
            f"{k.split('_vs_')[1]} {v:.1f}x" for k, v in r["ratios"].items()), ""]
    return lines


def _ticks(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    lines += ["## Controller tick without DDS (shipped policy, safety filter on)", "",
              "| rate | tick p50 | tick p99 | max | chunk-boundary tick p50 | p99 | "
              "filter p50 | filter p99 | after publish: ticks | p50 | p99 |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in results["ticks"]:
        lines.append(f"| {row['rate_hz']:g} Hz | {_f(row['tick']['p50'])} | "
                     f"{_f(row['tick']['p99'])} | {_f(row['tick']['max'])} | "
                     f"{_f(row['boundary_tick']['p50'])} | {_f(row['boundary_tick']['p99'])}"
                     f" | {_f(row['filter']['p50'])} | {_f(row['filter']['p99'])} | "
                     + _after_publish(row) + " |")
    floor = results.get("latency", {}).get("floor", {}).get("streaming_step", {}).get("p50")
    if floor:
        lines += ["", "Tick p99 / one streaming step p50: " + ", ".join(
            f"{row['rate_hz']:g} Hz {row['tick']['p99'] / floor:.1f}x"
            for row in results["ticks"]), ""]
    lines.append("")
    if "camera_ticks" in results:
        lines += _camera_ticks(results["camera_ticks"])
    return lines


def _camera_ticks(rows: list[dict[str, Any]]) -> list[str]:
    lines = ["### The camera checkpoint at 1 kHz: a chunk boundary while its plan runs", "",
             "policy_node's default checkpoint, a frame every 33 ms; the next chunk's two "
             "frames are encoded on the planner thread from plan_ahead before the boundary. "
             "late_plan wait: the boundary tick waits for that plan; continue (policy_node's "
             "default): the finished chunk's flow streams on until it is ready.", "",
             "| late_plan | boundaries | ticks streamed while a plan ran | boundary tick p50 "
             "| p99 | max | tick p99 | missed ticks |", "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        b = row["boundary_tick"]
        lines.append(f"| {row['late_plan']} | {row['boundaries']} | "
                     f"{row['late_plan_ticks']} | {_f(b['p50'])} | {_f(b['p99'])} | "
                     f"{_f(b['max'])} | {_f(row['tick']['p99'])} | {row['missed']} |")
    return lines + [""]


def _after_publish(row: dict[str, Any]) -> str:
    """policy_node's prefetch after a publish: share of ticks that ran one, p50, p99."""
    if "prefetch" not in row:  # a run from before prefetch
        return "n/a | n/a | n/a"
    if not row["prefetch_share"]:
        return "0% | - | -"
    return (f"{row['prefetch_share']:.0%} | {_f(row['prefetch']['p50'])} | "
            f"{_f(row['prefetch']['p99'])}")


def _nodes(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    conf = results.get("nodes_config", {})
    lines += ["## policy_node + sim_bridge over DDS (listener-side stamps)", "",
              f"Both nodes with their defaults (config/sim.yaml): checkpoint "
              f"`{conf.get('checkpoint')}`, the bridge's camera {conf.get('camera')}, "
              f"realtime_priority {conf.get('realtime_priority')} (SCHED_FIFO where "
              f"granted), {conf.get('timing')} timing.", "",
              "| rate | setpoints | published | missed | jitter p50 | jitter p99 | "
              "longest interval | node tick p50 | p99 | node missed | node late p99 | "
              "reflexes | every run: published, longest interval |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in results["nodes"]:
        n = row["node"]
        lines.append(
            f"| {row['rate_hz']:g} Hz | {row['setpoints']} | "
            f"{100 * row['published_fraction']:.2f}% | {row['missed']} "
            f"({100 * row['missed_fraction']:.3f}%) | {_f(row['jitter_ms_p50'])} | "
            f"{_f(row['jitter_ms_p99'])} | {_f(row['interval_ms_max'], 1)} | "
            f"{n.get('tick_ms_p50')} | {n.get('tick_ms_p99')} | {n.get('missed_ticks')} | "
            f"{n.get('tick_late_ms_p99')} | {row['bridge_reflexes']} | {_runs(row)} |")
    if any("runs" in row for row in results["nodes"]):
        lines += ["", "Each row is the median of its runs by the share published (a 2-core "
                  "VM's worst second differs from run to run); the last column lists every "
                  "run."]
    lines.append("")
    return lines


def _runs(row: dict[str, Any]) -> str:
    if "runs" not in row:  # a run from before the repeats
        return "one run"
    return "; ".join(f"{100 * r['published_fraction']:.2f}%, {r['interval_ms_max']:.1f} ms"
                     for r in row["runs"])


def _boundaries(results: dict[str, Any]) -> list[str]:
    boundaries = results["boundaries"]
    lines = ["## Chunk boundaries (8 actions a chunk)", "",
             "Reach over DDS (bridge + policy_node, the shipped camera checkpoint, "
             f"{boundaries.get('seconds', 20):g} s from the first setpoint, bridge seed "
             f"{boundaries.get('seed', '')}, setpoints as an independent listener received "
             "them), each `chunk_start`. Step: the setpoint step (max over joints, rad) into "
             "a chunk's first tick against inside a chunk. Kink: the mean |Δ²q| (max over "
             "joints) at the boundary against the same at a demo step inside a chunk (at "
             "100 Hz the flow bends at every demo step: its demonstrations are piecewise "
             "linear). Arm: the measured joints of /joint_states (100 Hz, max over joints, "
             "rad/s², rad/s³): what the hand feels.", "",
             "| rate | chunk_start | step at boundary (median) | in-chunk step | step ratio | "
             "kink at boundary | at a demo step | kink ratio | arm acceleration p99 | "
             "arm jerk p99 | reached | holds | missed |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in boundaries["dds"].values():
        kink, arm = row["kink"], row.get("arm", {})
        lines.append(f"| {row['rate_hz']:g} Hz | {row['chunk_start']} | "
                     f"{row['boundary_median']:.4f} | {row['in_chunk_median']:.4f} | "
                     f"{row['ratio']:.2f} | {kink['boundary']:.5f} | {kink['other']:.5f} | "
                     f"**{kink['ratio']:.2f}** | {_f(arm.get('acceleration_p99'), 2)}"
                     f" | {_f(arm.get('jerk_p99'), 1)} | "
                     f"{'yes' if row['success'] else 'no'} | {row['holds']} | {row['missed']} |")
    lines += ["", "Without DDS, on an arm whose readings stay at the start pose while the "
              "command moves on (a lag that grows along the chunk), 10 Hz:", "",
              "| chunk_start | boundary step median | in-chunk median | boundary / in-chunk |",
              "|---|---|---|---|"]
    for mode, row in boundaries["lagging_arm"].items():
        lines.append(f"| {mode} | {row['boundary_median']:.4f} | {row['in_chunk_median']:.4f}"
                     f" | {row['ratio']:.2f} |")
    lines += ["", "`measured` (the paper's execution) steps back by the tracking lag at "
              "every boundary; `blend` removes the step but not the kink (the new chunk's "
              "flow starts with another velocity); `crossfade` (the default) fades the "
              "finished chunk's flow, integrated on past its end, into the new one, so "
              "neither position nor velocity jumps.", ""]
    return lines


def _smoothness(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    lines += ["## Smoothness: sub-stepped SFP vs its 10 Hz actions interpolated", "",
              "Closed loop in the MuJoCo FR3 (reach, 3 seeds x 5 s). Left: the setpoint "
              "stream's finite differences at its own rate. Right: that stream as a "
              "position-interface controller at the 1 kHz servo executes it (linear "
              "between setpoints, as the JTC does with position-only points) and the "
              "bridge's libfranka-style checks on it.", "",
              "| rate | stream | velocity p99 (rad/s) | acceleration p99 (rad/s^2) | max | "
              "jerk p99 (rad/s^3) | max | servo acceleration max | servo jerk p99 | "
              "would-be reflexes at the servo | reached goal |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in results["smoothness"]:
        for kind in ("substepped", "interpolated"):
            r = row[kind]
            kinds = ", ".join(f"{k.split('_')[0]} {v}" for k, v in
                              sorted(r["reflex_kinds"].items()))
            lines.append(
                f"| {row['rate_hz']:g} Hz | {kind} | {r['velocity_p99']:.3f} | "
                f"{r['acceleration_p99']:.2f} | {r['acceleration_max']:.2f} | "
                f"{r['jerk_p99']:.1f} | {r['jerk_max']:.1f} | "
                f"{r['servo_acceleration_max']:.1f} | {r['servo_jerk_p99']:.1f} | "
                f"{r['reflexes']}{f' ({kinds})' if kinds else ''} | "
                f"{r['episodes_reaching_goal']}/{row['episodes']} |")
    lines += ["", "A position-interface servo that interpolates linearly turns every "
              "setpoint into a velocity corner. At 100 Hz the sub-stepped stream has ten "
              "times as many corners as the interpolated 10 Hz one, each about ten times "
              "smaller, so it counts more would-be reflexes at a lower peak acceleration; "
              "sent at the servo rate (1 kHz) SFP's own stream has no corners left. The "
              "sub-stepped acceleration and jerk maxima are the safety filter's caps "
              "(0.8 x the FR3's). On the effort interface (the shipped "
              "config/fr3_controllers.yaml) libfranka checks none of this.", ""]
    return lines


def _interfaces(results: dict[str, Any]) -> list[str]:
    rows = results["interfaces"]
    lines = ["## Which command interface at which rate (DDS, scored reach episodes)", "",
             f"policy_node (the shipped camera checkpoint) against sim_bridge, "
             f"{rows[0]['episodes']} reach episodes a row on seeds from 97000. Arm: "
             "/joint_states (100 Hz; max over joints, median over episodes of the p99, "
             "rad/s² and rad/s³): what the hand feels. Would-be reflexes: the bridge's "
             "libfranka checks at the 1 kHz servo on what the hardware executes (the position "
             "interface: the reference's velocity, acceleration and jerk; the effort "
             "interface: positions and measured velocities).", "",
             "| output | interface | trajectory starts at | rate | success | 95% CI | "
             "completion (s) | longest gap (ms) | ticks missed | setpoint jerk p99 | "
             "arm acc. p99 | arm jerk p99 | would-be reflexes | holds |", "|" + "---|" * 14]
    for r in rows:
        low, high = r["success_ci95"]
        kinds = ", ".join(f"{k.split('_')[0]} {v}"
                          for k, v in sorted(r["reflex_kinds"].items()))
        lines.append(
            f"| {r['output']} | {r['interface']} | {_start(r)} | {r['rate_hz']:g} Hz | "
            f"{r['successes']}/{r['episodes']} | {low:.2f}-{high:.2f} | "
            f"{_f(r['completion_s_mean'], 2)} | {_f(r['interval_ms_max'], 0)} | "
            f"{r['missed_ticks']} | {_f(r['setpoint_jerk_p99'], 1)} | "
            f"{_f(r['arm_acceleration_p99'], 2)} | {_f(r['arm_jerk_p99'], 0)} | "
            f"{r['would_be_reflexes']}{f' ({kinds})' if kinds else ''} | {r['holds']} |")
    lines += ["", "Trajectory starts at: where the JTC starts each new trajectory, the measured "
              "joints (interpolate_from_desired_state false) or the reference it was following "
              "(true). The bridge's arm is one PD-tracked model on both interfaces: it emulates "
              "the position interface's checks, not the FR3's tighter position tracking, so "
              "those rows overstate the velocity count, not the acceleration and jerk corners "
              "of a linearly interpolated reference.", ""]
    return lines


def _start(row: dict[str, Any]) -> str:
    """Where a JTC row's trajectories start."""
    if row["output"] != "joint_trajectory":
        return "-"
    return "the reference" if row["from_desired"] else "the measured joints"


def _bridge(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    lines += ["## sim_bridge with colour + aligned depth at 15 Hz", "",
              "| camera | real-time factor | frames/s delivered | rendered | dropped | "
              "render p50 | frame stamps = a joint-state stamp |",
              "|---|---|---|---|---|---|---|"]
    for row in results["bridge"]:
        lines.append(f"| {row['size']} | {row['real_time_factor']:.3f} | "
                     f"{row['frames_per_s']:.1f} | {row['frames_rendered']} | "
                     f"{row['frames_dropped']} | {row['render_ms_p50']:.1f} | "
                     f"{100 * row['frame_stamps_matching_a_physics_step']:.0f}% |")
    lines.append("")
    return lines


def _startup(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    row = results["startup"]
    lines += ["## policy_node start-up (shipped checkpoint, beside a running bridge)", "",
              "| start | exec -> active (s) | exec -> first setpoint (s) |", "|---|---|---|"]
    lines += [f"| {i + 1} | {a:.2f} | {f:.2f} |" for i, (a, f) in
              enumerate(zip(row["exec_to_active_s"], row["exec_to_first_setpoint_s"]))]
    lines += ["", f"Median exec -> active {row['exec_to_active_s_median']:.2f} s (target "
              "<= 3 s).", ""]
    return lines


def _training(results: dict[str, Any]) -> list[str]:
    section = results["training"]
    lines = ["## Image training throughput (Push-T, 96x96, batch "
             f"{section.get('batch_size', '-')})", ""]
    if "skipped" in section:
        return lines + [f"Not run: {section['skipped']}.", ""]
    lines += [f"{section['data']}; median of {section['steps']} steps each way. A step: the "
              "batch's data path, the forward (the encoder alone beside it, without "
              "gradients), backward + optimiser + EMA.", "",
              "| method | run as | data | encoder | forward | backward | steps/s | epochs/h | "
              "vs 1 thread |", "|---|---|---|---|---|---|---|---|---|"]
    for row in section["rows"]:
        windows = row["windows"]
        for name, label in (("one_thread", "1 thread"), ("two_threads", "2 threads"),
                            ("compiled", "1 thread, encoders compiled")):
            if name not in row:
                continue
            r = row[name]
            ms, rate = r["ms"], r["steps_per_s"]
            lines.append(
                f"| {row['variant']} | {label} | {ms['data']:.1f} | {ms['encoder']:.1f} | "
                f"{ms['forward']:.1f} | {ms['backward']:.1f} | {rate:.2f} | "
                f"{rate * 3600 * section['batch_size'] / windows:.1f} | "
                f"{rate / row['one_thread']['steps_per_s']:.2f} |")
        rate = row["torchrun_2"]["steps_per_s"]
        lines.append(f"| {row['variant']} | torchrun, 2 processes | - | - | - | - | "
                     f"{rate:.2f} | {rate * 3600 * section['batch_size'] / windows:.1f} | "
                     f"{row['speedup_torchrun_2']:.2f} |")
    return lines + [""]


SECTIONS = {"latency": _latency, "ticks": _ticks, "nodes": _nodes, "boundaries": _boundaries,
            "smoothness": _smoothness, "interfaces": _interfaces, "bridge": _bridge,
            "startup": _startup, "training": _training}


def markdown(results: dict[str, Any]) -> str:
    """The page: a header naming the run and the machine, then each section it ran."""
    m = results["machine"]
    made = results.get("made", {})
    runs = {(m["command"], m["date"]) for m in made.values()}
    lines = ["# Streaming performance", "",
             (f"Made by `{results['command']}` on {results['date']} in one run; ratios are "
              "side by side within it." if len(runs) <= 1 else
              f"Latest run `{results['command']}` on {results['date']}; a section another "
              "run made says which; ratios are side by side within a run.") + " Machine: "
             f"{m['cpu']}, {m['cores']} cores, Python {m['python']}, torch {m['torch']} "
             f"({m['torch_threads']} thread), numpy {m['numpy']}, MuJoCo {m['mujoco']}; "
             "no GPU. Every figure in ms unless named otherwise.", ""]
    for key, section in SECTIONS.items():
        if key in results:
            part = section(results)
            if len(runs) > 1 and key in made and (made[key]["command"], made[key]["date"]) \
                    != (results["command"], results["date"]):
                part[1:1] = ["", f"(This section: `{made[key]['command']}` on "
                             f"{made[key]['date']}.)"]
            lines += part
    return "\n".join(lines) + "\n"
