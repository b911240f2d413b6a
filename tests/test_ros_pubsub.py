"""Real cross-process ROS 2 pub/sub: two separate rclpy processes on this run's domain.

Checks that the PyPI ROS 2 stack (rclpy + rmw_fastrtps_cpp) can actually move messages between
processes here, reliably and in order, with the discovery settings of tests/conftest.py.
"""
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

HELPERS = Path(__file__).resolve().parent / "helpers"
N = 50
BUDGET_S = 25.0  # whole test, both processes; keeps a broken graph from hanging CI


def _stop(proc):
    if proc.poll() is None:
        proc.kill()
    try:
        out, err = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        out, err = "", ""
    return out or "", err or ""


@pytest.mark.ros
def test_messages_cross_process_in_order(ros_env):
    topic = "/vkc_test/chatter_" + uuid.uuid4().hex[:8]
    t0 = time.monotonic()
    sub = subprocess.Popen(
        [sys.executable, str(HELPERS / "ros_subscriber.py"), topic, str(N), "--timeout-s", "20"],
        env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    pub = subprocess.Popen(
        [sys.executable, str(HELPERS / "ros_publisher.py"), topic, str(N), "--wait-s", "15"],
        env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        sub_out, sub_err = sub.communicate(timeout=BUDGET_S)
        pub_out, pub_err = pub.communicate(timeout=max(1.0, BUDGET_S - (time.monotonic() - t0)))
    except subprocess.TimeoutExpired:
        sub_out, sub_err = _stop(sub)
        pub_out, pub_err = _stop(pub)
        pytest.fail(f"pub/sub did not finish within {BUDGET_S} s\n--- subscriber:\n{sub_out}"
                    f"{sub_err}\n--- publisher:\n{pub_out}{pub_err}")
    finally:
        for proc in (sub, pub):
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=5)

    report = (f"--- subscriber rc={sub.returncode}:\n{sub_out}{sub_err}\n"
              f"--- publisher rc={pub.returncode}:\n{pub_out}{pub_err}")
    got = [line[len("RECV "):] for line in sub_out.splitlines() if line.startswith("RECV ")]
    assert pub.returncode == 0, report
    assert sub.returncode == 0, report
    assert got == [f"msg {i}" for i in range(N)], report
