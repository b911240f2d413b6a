"""How long a new participant (the rig) takes to discover a subscriber that was already running.

A subscriber (``tests/helpers/ros_subscriber.py``) runs first; then ``tests/helpers/discovery_probe.py``
joins the graph N times in turn, once with the rig's Fast DDS profile (virtual_kc.ros.discovery)
and once with Fast DDS's defaults, and reports the time until its publisher matched the
subscription. This is what sets the rig's minimum time in the graph (``grace_s``) and so the wall
time of a short run. Own ROS domain (away from the tests'), localhost only.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
HELPERS = REPO / "tests" / "helpers"
TOPIC = "/vkc_bench/discovery"


def _env():
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(202 + os.getpid() % 30)  # away from the tests' 1..101 and e2e's 102..201
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    env.pop("VIRTUAL_KC_FASTDDS_PROFILE", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _stats(times):
    ok = sorted(t for t in times if t >= 0)
    return {"joins": len(times), "matched": len(ok), "match_s": times,
            "median_s": statistics.median(ok) if ok else None,
            "p90_s": ok[min(len(ok) - 1, int(0.9 * len(ok)))] if ok else None,
            "max_s": ok[-1] if ok else None, "over_1s": sum(t > 1.0 for t in ok),
            "unmatched": len(times) - len(ok)}


def discovery(plan) -> dict:
    n = 3 if plan.smoke else 30
    env = _env()
    sub = subprocess.Popen([sys.executable, str(HELPERS / "ros_subscriber.py"), TOPIC, "100000000",
                            "--timeout-s", "600"], env=env, stdin=subprocess.DEVNULL,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out = {"joins_each": n}
    try:
        if sub.stdout.readline().strip() != "READY":
            return {"error": "the subscriber did not start: " + sub.stderr.read()[-500:]}
        for key, flags in (("with_profile", []), ("fastdds_defaults", ["--fastdds-defaults"])):
            if plan.smoke and flags:
                continue
            p = subprocess.run([sys.executable, str(HELPERS / "discovery_probe.py"), TOPIC, str(n), *flags],
                               env=env, capture_output=True, text=True, timeout=60 + 10 * n)
            if p.returncode != 0:
                out[key] = {"error": p.stderr[-800:]}
                continue
            got = json.loads(p.stdout.strip().splitlines()[-1])
            out[key] = dict(_stats(got["match_s"]), profile_applied=got["profile_applied"])
    finally:
        sub.kill()
        sub.communicate(timeout=10)
    return out


def _measured(d):
    """(how the probe joined, its stats) for each measured set of joins, profile first."""
    for key, how in (("with_profile", "with the rig's Fast DDS profile"), ("fastdds_defaults", "with Fast DDS defaults")):
        r = d.get(key)
        if r and "error" not in r:
            yield how, r


def text_lines(d) -> list:
    return [f"Discovery of a running subscriber by a new participant, {how}: median {r['median_s']:.3f} s, "
            f"p90 {r['p90_s']:.3f} s, max {r['max_s']:.3f} s, {r['over_1s']}/{r['joins']} over 1 s, "
            f"{r['unmatched']} never (5 s)" for how, r in _measured(d)]


def markdown_rows(d) -> list:
    return [f"| new participant discovers a running subscriber, {how} ({r['joins']} joins) | "
            f"median {r['median_s']:.2f} s, max {r['max_s']:.2f} s, {r['over_1s']} over 1 s | - | - |"
            for how, r in _measured(d)]
