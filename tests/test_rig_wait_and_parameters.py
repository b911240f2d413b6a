"""The rig's ``--wait-for-subscribers`` (any topic counts) and its ROS parameters (issue 12,
items 2 and 9), each against a real ``rig`` process."""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from virtual_kc.sinks.ros_sink import subscribing_nodes

REPO = Path(__file__).resolve().parents[1]
HELPERS = REPO / "tests" / "helpers"
SEQUENCE = "lateral"
N_STEPS = 34  # lateral.yaml
BUDGET_S = 30.0


def _rig(args, env):
    return subprocess.Popen([sys.executable, "-m", "virtual_kc.ros.rig", *args], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _read_until(stream, word, proc, t0, budget=15.0):
    """Lines of ``stream`` up to the first one containing ``word`` (all lines read so far)."""
    lines = []
    while time.monotonic() - t0 < budget:
        line = stream.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        lines.append(line)
        if word in line:
            return lines
    raise AssertionError(f"{word!r} not seen (rc={proc.poll()}): {''.join(lines)[-3000:]}")


def _kill(*procs):
    for p in procs:
        if p is not None and p.poll() is None:
            p.kill()
            p.wait(timeout=5)


# ------------------------------------------------------------------------------------------------
# 2. --wait-for-subscribers N counts distinct subscribing nodes on any of the rig's topics
# ------------------------------------------------------------------------------------------------

def _info(ns, name, participant, entity):
    return SimpleNamespace(node_namespace=ns, node_name=name,
                           endpoint_gid=[participant] * 12 + [0, 0, entity, 4])


class _Graph:
    """A node's view of the graph: topic -> [TopicEndpointInfo-like]."""

    def __init__(self, by_topic):
        self.by_topic = by_topic

    def get_subscriptions_info_by_topic(self, topic):
        return list(self.by_topic.get(topic, []))


def test_subscribing_nodes_counts_each_node_once_over_all_topics():
    graph = _Graph({
        "/virtual_kc/wheel/pose": [_info("/", "bench", 1, 1), _info("/", "echo", 2, 1)],
        "/virtual_kc/bushings/LARc": [_info("/", "bench", 1, 2)],  # the same node again
        "/virtual_kc/status": [_info("/", "bench", 3, 1),          # same name, other process
                               _info("/virtual_kc", "rig", 4, 9)],  # the rig itself
    })
    topics = list(graph.by_topic)
    assert len(subscribing_nodes(graph, topics[:1])) == 2
    assert len(subscribing_nodes(graph, topics[:2])) == 2
    assert len(subscribing_nodes(graph, topics, exclude=("/virtual_kc", "rig"))) == 3
    assert len(subscribing_nodes(graph, topics)) == 4
    assert subscribing_nodes(graph, ["/virtual_kc/load"]) == set()


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("topic,msgtype", [("wheel/pose", "geometry_msgs/msg/PoseStamped"),
                                           ("bushings/LARc", "geometry_msgs/msg/WrenchStamped")])
def test_one_subscriber_on_any_one_topic_starts_the_run(tmp_path, ros_env, topic, msgtype):
    """The rig waits (nothing solved) until one node subscribes to ``topic`` alone; then the run
    starts and that volatile subscriber gets every step."""
    run_dir = tmp_path / "run"
    t0 = time.monotonic()
    rig = _rig(["--sequence", SEQUENCE, "--out", str(run_dir), "--no-rerun",
                "--wait-for-subscribers", "1"], ros_env)
    sub = None
    try:
        _read_until(rig.stderr, "waiting for 1 subscriber", rig, t0)
        time.sleep(1.0)
        assert rig.poll() is None, rig.communicate(timeout=5)
        partial = run_dir / "results.csv.partial"
        solved = len(partial.read_text().splitlines()) - 1 if partial.exists() else 0
        assert solved <= 0, "the rig started without a subscriber"
        sub = subprocess.Popen([sys.executable, str(HELPERS / "ros_subscriber.py"),
                                f"/virtual_kc/{topic}", str(N_STEPS), "--type", msgtype,
                                "--timeout-s", "20"],
                               env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        rig_out, rig_err = rig.communicate(timeout=BUDGET_S - (time.monotonic() - t0))
        sub_out, sub_err = sub.communicate(timeout=max(5.0, BUDGET_S - (time.monotonic() - t0)))
    finally:
        _kill(rig, sub)
    assert rig.returncode == 0, rig_err[-3000:]
    assert sub.returncode == 0 and f"DONE {N_STEPS}" in sub_out, (sub_out, sub_err[-2000:])
    assert (run_dir / "results.csv").is_file()


# ------------------------------------------------------------------------------------------------
# 9. the node's parameters hold the values in effect; read-only ones refuse, dynamic ones act
# ------------------------------------------------------------------------------------------------

def _params(ops, env, timeout=20.0):
    """Run tests/helpers/param_client.py against the rig: [(op, result), ...]."""
    proc = subprocess.run([sys.executable, str(HELPERS / "param_client.py"), "/virtual_kc/rig",
                           json.dumps(ops)], env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
    return [json.loads(line)["result"] for line in proc.stdout.splitlines()]


def test_dynamic_parameter_values_are_checked():
    from virtual_kc.ros.parameters import DYNAMIC, check_value

    assert set(DYNAMIC) == {"rate", "hold"}
    assert check_value("rate", 0.0) is None and check_value("rate", 50.0) is None
    for bad in (-1.0, float("nan"), float("inf"), "fast", True):
        assert "rate must be" in check_value("rate", bad), bad
    assert check_value("hold", False) is None and "hold must be" in check_value("hold", 1)


@pytest.mark.ros
@pytest.mark.slow
def test_parameters_show_the_settings_in_effect_and_rate_and_hold_take_effect(tmp_path, ros_env):
    """``rig --rate 2 --hold``: ``rate`` raised during the run makes the rest of it fast; during
    the hold every parameter reads the value in effect (option, parameter or default), every
    read-only one refuses a set with a reason, and ``hold`` false ends the hold with exit 0."""
    from virtual_kc.kc.rows import read_csv
    from virtual_kc.resources import resolve_resource
    from virtual_kc.ros.rig import PARAMETERS

    run_dir = tmp_path / "run"
    t0 = time.monotonic()
    rig = _rig(["--sequence", "lateral.yaml", "--out", str(run_dir), "--rate", "2", "--hold",
                "--ros-args", "-p", "no_rerun:=true", "-p", "exaggerate:=5"], ros_env)
    try:
        _read_until(rig.stderr, "34 steps on", rig, t0)
        # at 2 Hz the 34 steps take 16.5 s; raised to 1000 Hz (an integer, as `ros2 param set
        # rate 1000` sends it) the rest goes at once
        (sets,) = _params([["set", [["rate", 1000]]]], ros_env)
        t_set = time.monotonic()
        assert sets == [{"name": "rate", "successful": True, "reason": ""}]
        _read_until(rig.stdout, "rig: complete", rig, t0, budget=BUDGET_S)
        assert time.monotonic() - t_set < 8.0, "the new rate did not take effect"
        rows = read_csv(run_dir / "results.csv")
        assert len(rows) == N_STEPS
        read_only = [n for n in PARAMETERS if n not in ("rate", "hold")]
        got, refused, bad_rate, described, after = _params([
            ["get", list(PARAMETERS)],
            ["set", [[n, "x" if isinstance(PARAMETERS[n][0], str) else PARAMETERS[n][0]]
                     for n in read_only]],
            ["set", [["rate", -1.0], ["rate", "fast"], ["hold", 3]]],
            ["describe", ["sequence", "rate"]],
            ["get", ["sequence", "rate"]],
        ], ros_env)
        assert rig.poll() is None, "the rig did not hold"
        (stop,) = _params([["set", [["hold", False]]]], ros_env)
        assert stop[0]["successful"], stop
        rig_out, rig_err = rig.communicate(timeout=10)
    finally:
        _kill(rig)
    assert rig.returncode == 0, rig_err[-3000:]  # the hold ended by the parameter, not a signal
    assert got == {
        "sequence": "lateral.yaml",                               # option
        "model": str(resolve_resource("double_wishbone.yaml", "config")),  # the sequence's model
        "out": str(run_dir), "rate": 1000.0, "hold": True, "no_rerun": True,  # parameter
        "exaggerate": 5.0, "wait_for_subscribers": 0, "no_mcap": False,      # defaults
        "rerun": "file", "on_failure": "stop", "force": False, "debug": False,
        "live": False, "wheel_pad": False, "geometry_rate": 20.0,                 # the live rig's (issue 17)
        "set": "",                                                                # --set (issue 26)
        "profile": "full", "full_every": 10}                                      # the live profiles (issue 31)
    assert [r["name"] for r in refused] == read_only
    for r in refused:
        assert not r["successful"] and r["reason"] == f"Trying to set a read-only parameter: {r['name']}.", r
    assert [r["successful"] for r in bad_rate] == [False, False, False]
    assert "rate must be >= 0 Hz" in bad_rate[0]["reason"]
    assert described["sequence"]["read_only"] and "fixed when the run starts" in \
        described["sequence"]["additional_constraints"]
    assert not described["rate"]["read_only"] and "steps per second" in described["rate"]["description"]
    assert after == {"sequence": "lateral.yaml", "rate": 1000.0}
    assert "parameter hold set to False" in rig_err
