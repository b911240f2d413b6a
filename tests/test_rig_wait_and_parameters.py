"""The rig's ``--wait-for-subscribers`` (any topic counts) and its ROS parameters (issue 12,
items 2 and 9), each against a real ``rig`` process."""
from __future__ import annotations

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
        sub = subprocess.Popen([sys.executable, str(HELPERS / "one_topic_subscriber.py"),
                                f"/virtual_kc/{topic}", msgtype, str(N_STEPS), "--timeout-s", "20"],
                               env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        rig_out, rig_err = rig.communicate(timeout=BUDGET_S - (time.monotonic() - t0))
        sub_out, sub_err = sub.communicate(timeout=max(5.0, BUDGET_S - (time.monotonic() - t0)))
    finally:
        _kill(rig, sub)
    assert rig.returncode == 0, rig_err[-3000:]
    assert sub.returncode == 0 and f"DONE {N_STEPS}" in sub_out, (sub_out, sub_err[-2000:])
    assert (run_dir / "results.csv").is_file()
