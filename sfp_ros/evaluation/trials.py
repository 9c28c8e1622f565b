"""`trials`: scored rollouts of policy_node, on the robot or in the simulator: one loop.

    ros2 run sfp_ros trials --judge operator --trials 20 --out trials/pick   # on the robot
    ros2 run sfp_ros trials --judge sim --trials 50 --out trials/sim         # beside the bridge

A trial: the judge prepares the scene (on the robot: a slow joint-space move home, then the
operator resets the scene and hands control over, Enter or the service ~/ready; in the
simulator: nothing, the bridge is at a fresh episode), policy_node is activated and streams
until the judge has an outcome (the operator's s / f or ~/success / ~/failure; the bridge's
/sim/task_success) or the time limit has passed since the first setpoint, then it is
deactivated and the judge closes the trial (the simulator resets to the next seed). With
--record the recorder records each rollout. Every trial is appended to <out>/trials.json
as it ends, with a running tally and its 95% interval; a rerun with the same --out resumes.
`evaluate --transport dds` runs this loop with the simulator's judge.
"""
from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
from lifecycle_msgs.msg import Transition

from sfp_ros.evaluation.intervals import wilson_interval
from sfp_ros.evaluation.probe import TopicProbe
from sfp_ros.robot import topics
from sfp_ros.robot.fr3 import ARM_DOF, FR3, START_POSE

EVENT_TIMEOUT = 30.0  # s for a node to report a transition or a reset (a busy machine)
NOTHING_CAME = 5.0  # s past the time limit when no setpoint came at all
OUTCOME_MARGIN = 0.1  # s of joint states dropped before an outcome arrived


@dataclass
class Rollout:
    """seed (None on the robot), success, seconds (activate -> end), setpoint times and
    positions, holds (separate holds by Hold.key), how it ended (for people), and the arm's
    joints as /joint_states measured them while it streamed (header stamps, first
    ARM_DOF)."""

    seed: int | None
    success: bool
    seconds: float
    times: list[float] = field(repr=False)
    positions: list[np.ndarray] = field(repr=False)
    first_setpoint_s: float | None
    holds: dict[str, int]
    ended: str = ""
    arm_times: list[float] = field(default_factory=list, repr=False)
    arm: list[np.ndarray] = field(default_factory=list, repr=False)

    @property
    def hold_count(self) -> int:
        return sum(self.holds.values())

    def line(self, index: int) -> str:
        """One line per rollout; a failure says why."""
        head = f"episode {index}" + (f" (seed {self.seed})" if self.seed is not None else "")
        head += ": "
        if self.success:
            return head + f"success after {self.seconds:.1f} s, {len(self.times)} setpoints"
        why = f"time-out after {self.seconds:.1f} s, {len(self.times)} setpoints"
        if self.ended:
            why += f", {self.ended}"
        if self.holds:
            why += f"; {self.hold_count} hold(s): " + ", ".join(
                f"{key} x{n}" for key, n in sorted(self.holds.items()))
        return head + "failure: " + why

    def record(self) -> dict:
        """What trials.json keeps of it (no streams)."""
        return {k: v for k, v in asdict(self).items()
                if k not in ("times", "positions", "arm_times", "arm")} | \
            {"setpoints": len(self.times)}


class Judge(Protocol):
    """Who prepares the scene and scores a trial."""

    time_limit: float

    def prepare(self, index: int) -> None: ...

    def outcome(self) -> bool | None: ...

    def close(self, index: int) -> Verdict: ...


@dataclass(frozen=True)
class Verdict:
    """How a trial ended: success, a sentence for people, the simulator's seed (None on
    the robot)."""

    success: bool
    ended: str
    seed: int | None = None


class SimJudge:
    """The simulator scores itself: success on /sim/task_success, /sim/reset after each
    trial (the ended episode's status says how it ended)."""

    def __init__(self, probe: TopicProbe, time_limit: float) -> None:
        self.probe, self.time_limit = probe, time_limit

    def prepare(self, index: int) -> None:
        self.probe.success = False

    def outcome(self) -> bool | None:
        return True if self.probe.success else None

    def close(self, index: int) -> Verdict:
        success = self.probe.success
        ended = self.probe.next_episode(EVENT_TIMEOUT)
        return Verdict(success, ended.value["progress"], int(ended.value["seed"]))


class OperatorJudge:
    """A person at the robot: before each trial the arm moves home (joint space, home_speed
    of the FR3's velocity limits) and the operator resets the scene, then hands control to
    the policy (Enter, or the service /sfp_trials/ready); s / f (or ~/success, ~/failure)
    label the outcome, during the rollout or after the time limit ended it."""

    def __init__(self, probe: TopicProbe, time_limit: float, home: np.ndarray,
                 home_speed: float = 0.2, keys: bool = True) -> None:
        from std_srvs.srv import Trigger
        from trajectory_msgs.msg import JointTrajectory
        self.probe, self.time_limit = probe, time_limit
        self.home, self.home_speed = np.asarray(home, np.float64), home_speed
        self.ready = threading.Event()
        self.label: bool | None = None
        node = probe.node
        for name, action in (("ready", self.ready.set), ("success", lambda: self._set(True)),
                             ("failure", lambda: self._set(False))):
            node.create_service(Trigger, f"/sfp_trials/{name}", self._service(action))
        self.pub_home = node.create_publisher(JointTrajectory, FR3.setpoint_topic, 10)
        if keys and sys.stdin.isatty():
            threading.Thread(target=self._keys, daemon=True).start()

    def _set(self, success: bool) -> None:
        self.label = success

    @staticmethod
    def _service(action: Callable[[], None]):
        def serve(request, response):
            action()
            response.success, response.message = True, "ok"
            return response
        return serve

    def _keys(self) -> None:
        for line in sys.stdin:
            key = line.strip().lower()
            if key == "":
                self.ready.set()
            elif key in ("s", "f"):
                self._set(key == "s")

    def home_move(self) -> float:
        """One slow trajectory from the measured joints home; returns its duration (s)."""
        from sfp_ros.ros.conversions import trajectory_message
        if not self.probe.wait(lambda: bool(self.probe.joints), EVENT_TIMEOUT):
            raise RuntimeError(f"no joint states on {FR3.joint_states_topic}")
        here = self.probe.joints[-1].value[:ARM_DOF]
        speed = FR3.dq_max * self.home_speed
        duration = max(1.0, float(np.max(np.abs(self.home - here) / speed)))
        self.pub_home.publish(trajectory_message(list(FR3.arm_joints), self.home, duration))
        self.probe.wait(lambda: np.abs(self.probe.joints[-1].value[:ARM_DOF]
                                       - self.home).max() < 0.01, duration + 5.0)
        return duration

    def prepare(self, index: int) -> None:
        self.home_move()
        print(f"[trials] trial {index}: reset the scene, then Enter (or /sfp_trials/ready) "
              "to hand control to the policy; s / f label it", flush=True)
        self.ready.wait()

    def outcome(self) -> bool | None:
        return self.label

    def close(self, index: int) -> Verdict:
        if self.label is None:
            print(f"[trials] trial {index}: time limit; label it (s / f)", flush=True)
            while self.label is None:
                time.sleep(0.05)
        verdict = Verdict(self.label, "labelled by the operator")
        self.ready.clear()  # the next trial waits for its own hand-over and label (one
        self.label = None   # given early, while the arm went home, counts for it)
        return verdict


class PolicyLink:
    """policy_node's lifecycle, each transition confirmed by its diagnostics report."""

    def __init__(self, probe: TopicProbe) -> None:
        self.probe = probe

    def transition(self, transition_id: int, state: str) -> dict[str, str]:
        probe = self.probe
        mark = probe.mark(topics.POLICY_STATUS)
        if not probe.transition(transition_id):
            raise RuntimeError(f"policy_node refused lifecycle transition {transition_id}")
        report = probe.wait_diagnostics(topics.POLICY_STATUS, mark,
                                        lambda v: v["state"] == state, EVENT_TIMEOUT)
        if report is None:
            raise RuntimeError(f"policy_node never reported state {state!r}")
        return report.value

    def configured(self) -> dict[str, str]:
        """Inactive and configured, whatever state it was found in (autostart: true leaves
        it streaming, false unconfigured)."""
        state = self.probe.diagnostics.get(topics.POLICY_STATUS, {}).get("state")
        if state == "active":
            return self.transition(Transition.TRANSITION_DEACTIVATE, "inactive")
        if state == "inactive":
            return self.probe.diagnostics[topics.POLICY_STATUS]
        return self.transition(Transition.TRANSITION_CONFIGURE, "inactive")


def holds_between(before: dict[str, str], after: dict[str, str]) -> dict[str, int]:
    """Separate holds by Hold.key between two policy_node diagnostics reports."""
    counts = {}
    for key, value in after.items():
        if key.startswith("holds."):
            n = int(value) - int(before.get(key, "0"))
            if n:
                counts[key[len("holds."):]] = n
    return counts


def run_trials(probe: TopicProbe, judge: Judge, count: int, first: int = 0,
               recorder: "RecorderLink | None" = None,
               on_trial: Callable[[int, Rollout], None] | None = None) -> list[Rollout]:
    """Trials first .. first + count - 1 of policy_node (configured here if need be)."""
    link = PolicyLink(probe)
    inactive = link.configured()
    results = []
    for index in range(first, first + count):
        judge.prepare(index)
        if recorder is not None:
            recorder.start()
        start_rollout, start_joints = len(probe.setpoints), len(probe.joints)
        start = time.monotonic()
        link.transition(Transition.TRANSITION_ACTIVATE, "active")

        def done() -> bool:
            stream = probe.setpoints[start_rollout:]
            return judge.outcome() is not None or (
                bool(stream) and time.monotonic() - stream[0].arrival >= judge.time_limit)
        probe.wait(done, judge.time_limit + NOTHING_CAME)
        finished = time.monotonic()
        elapsed = finished - start
        before, inactive = inactive, link.transition(Transition.TRANSITION_DEACTIVATE,
                                                     "inactive")
        verdict = judge.close(index)
        if recorder is not None:
            recorder.finish(verdict.success)
        stream = probe.setpoints[start_rollout:]  # close() took joint states: none in flight
        # the arm while it streamed, before the outcome came (a simulator resets the scene
        # then: joint states around that moment may be the next scene's)
        end = min(stream[-1].arrival, finished - OUTCOME_MARGIN) if stream else 0.0
        joints = [j for j in probe.joints[start_joints:]
                  if stream and stream[0].arrival <= j.arrival <= end]
        rollout = Rollout(seed=verdict.seed, success=bool(verdict.success), seconds=elapsed,
                          times=[s.arrival for s in stream],
                          positions=[s.value for s in stream],
                          first_setpoint_s=stream[0].arrival - start if stream else None,
                          holds=holds_between(before, inactive), ended=verdict.ended,
                          arm_times=[j.stamp for j in joints],
                          arm=[j.value[:ARM_DOF] for j in joints])
        results.append(rollout)
        if on_trial is not None:
            on_trial(index, rollout)
    return results


class RecorderLink:
    """The recorder's services around each rollout: start before, keep (labelled) after."""

    def __init__(self, probe: TopicProbe) -> None:
        from std_srvs.srv import Trigger
        self.probe, self.Trigger = probe, Trigger
        self.clients = {name: probe.node.create_client(Trigger, f"/sfp_recorder/{name}")
                        for name in ("start", "keep_success", "keep_failure")}

    def _call(self, name: str) -> None:
        answer = self.probe.call(self.clients[name], self.Trigger.Request(), EVENT_TIMEOUT)
        if not answer.success:
            raise RuntimeError(f"recorder {name}: {answer.message}")

    def start(self) -> None:
        self.probe.settle(list(self.clients.values()), EVENT_TIMEOUT)
        self._call("start")

    def finish(self, success: bool) -> None:
        self._call("keep_success" if success else "keep_failure")


class Tally:
    """<out>/trials.json: every trial so far and the running success rate (resumable)."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / "trials.json"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.trials = json.loads(self.path.read_text())["trials"] if self.path.exists() else []

    def add(self, rollout: Rollout) -> str:
        self.trials.append(rollout.record())
        wins, n = sum(t["success"] for t in self.trials), len(self.trials)
        low, high = wilson_interval(wins, n)
        tmp = self.path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps({"trials": self.trials, "successes": wins, "n": n,
                                   "success_ci95": [low, high]}, indent=1))
        tmp.replace(self.path)  # a crash never leaves half a file
        return f"{wins}/{n} = {wins / n:.0%} (95% interval {low:.0%}-{high:.0%})"


def main(argv: list[str] | None = None) -> int:
    import rclpy
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--judge", choices=("operator", "sim"), default="operator")
    parser.add_argument("--trials", type=int, default=20, help="trials in all (resumes)")
    parser.add_argument("--out", type=Path, default=Path("trials"))
    parser.add_argument("--time-limit", type=float, default=30.0, help="s of streaming")
    parser.add_argument("--home-speed", type=float, default=0.2,
                        help="fraction of the FR3's joint velocity limits for the home move")
    parser.add_argument("--record", action="store_true",
                        help="the recorder (running) records each rollout")
    args = parser.parse_args(argv)
    tally = Tally(args.out)
    remaining = args.trials - len(tally.trials)
    if remaining <= 0:
        print(f"[trials] {args.out}: all {len(tally.trials)} trials done")
        return 0
    rclpy.init()
    probe = TopicProbe("sfp_trials")
    try:
        judge = SimJudge(probe, args.time_limit) if args.judge == "sim" else \
            OperatorJudge(probe, args.time_limit, START_POSE, args.home_speed)
        recorder = RecorderLink(probe) if args.record else None
        if not probe.wait(lambda: topics.POLICY_STATUS in probe.diagnostics, EVENT_TIMEOUT):
            print("[trials] policy_node is not running (no diagnostics)", file=sys.stderr)
            return 1
        run_trials(probe, judge, remaining, len(tally.trials), recorder,
                   on_trial=lambda i, r: print(f"[trials] {r.line(i)}; {tally.add(r)}",
                                               flush=True))
    finally:
        probe.close()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
