"""`trials`: the loop that scores policy_node on the robot (an operator's judge) and in the
simulator (the bridge's), resumable, with a running tally."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from sfp_ros.evaluation.trials import Rollout, Tally


def _rollout(success: bool) -> Rollout:
    return Rollout(seed=None, success=success, seconds=3.0, times=[0.0, 0.1],
                   positions=[], first_setpoint_s=0.2, holds={"stale.image": 1})


def test_the_tally_resumes_and_reports_a_wilson_interval(tmp_path):
    tally = Tally(tmp_path)
    tally.add(_rollout(True))
    assert tally.add(_rollout(False)) == "1/2 = 50% (95% interval 9%-91%)"
    again = Tally(tmp_path)  # a crash, a new run with the same --out
    assert len(again.trials) == 2
    assert again.add(_rollout(True)).startswith("2/3 = 67%")
    saved = json.loads((tmp_path / "trials.json").read_text())
    assert saved["n"] == 3 and saved["trials"][0]["holds"] == {"stale.image": 1}
    assert saved["trials"][0]["setpoints"] == 2 and "times" not in saved["trials"][0]


rclpy = pytest.importorskip("rclpy")


@pytest.mark.ros
def test_trials_with_an_operator_and_with_the_simulator_judge_one_loop(tmp_path):
    """The installed `trials` against sim_bridge + policy_node: an operator (the test, by
    the services) hands over and labels a trial; the simulator's judge scores two, and a
    second run with the same --out resumes at the third."""
    from std_srvs.srv import Trigger
    from sfp_ros.checkpoints import PRIVILEGED_CHECKPOINT
    from sfp_ros.evaluation.probe import TopicProbe
    from sfp_ros.ros import launcher
    config = launcher.config_file("sim.yaml")
    bridge = launcher.start("sim_bridge", config, {"seed": 20_050, "camera_enabled": False},
                            log=tmp_path / "bridge.log")
    policy = launcher.start("policy_node", config, {"autostart": False,
                                                    "checkpoint": str(PRIVILEGED_CHECKPOINT)},
                            log=tmp_path / "policy.log")
    trials_exe = str(launcher.executable("trials"))
    rclpy.init()
    probe = TopicProbe("trials_operator")
    operator = subprocess.Popen([sys.executable, trials_exe, "--judge", "operator",
                                 "--trials", "1", "--out", str(tmp_path / "robot"),
                                 "--time-limit", "8"], stdout=subprocess.PIPE, text=True)
    try:
        ready = probe.node.create_client(Trigger, "/sfp_trials/ready")
        success = probe.node.create_client(Trigger, "/sfp_trials/success")
        assert probe.call(ready, Trigger.Request(), timeout=60.0).success  # hand over
        assert probe.wait(lambda: len(probe.setpoints) > 5, 60.0)  # the policy streams
        assert probe.call(success, Trigger.Request(), timeout=30.0).success  # labelled
        out, _ = operator.communicate(timeout=60)
        assert operator.returncode == 0, out
        robot = json.loads((tmp_path / "robot" / "trials.json").read_text())
        assert robot["n"] == 1 and robot["trials"][0]["success"] is True
        assert robot["trials"][0]["setpoints"] > 0 and "1/1 = 100%" in out  # it streamed
        probe.next_episode(30.0)  # the simulator's judge starts from a fresh episode
        for total in (2, 3):  # the second run resumes
            result = subprocess.run([sys.executable, trials_exe, "--judge", "sim", "--trials",
                                     str(total), "--out", str(tmp_path / "sim"),
                                     "--time-limit", "8"],
                                    capture_output=True, text=True, timeout=180)
            assert result.returncode == 0, result.stdout + result.stderr
        sim = json.loads((tmp_path / "sim" / "trials.json").read_text())
        assert sim["n"] == 3 and sum(t["success"] for t in sim["trials"]) >= 2
        # the bridge's own seeds (its episode status): 20050 was the operator's trial
        assert [t["seed"] for t in sim["trials"]] == [20051, 20052, 20053]
        assert "episode 2 (seed 20053)" in result.stdout  # the resumed run ran only the third
    finally:
        if operator.poll() is None:
            operator.kill()
        probe.close()
        rclpy.try_shutdown()
        codes = launcher.stop(policy), launcher.stop(bridge)
    assert codes == (0, 0)
