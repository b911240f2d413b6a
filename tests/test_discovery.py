"""The rig's DDS set-up (virtual_kc.ros.discovery): when the Fast DDS profile applies, what it is,
and that with it a newly joined participant discovers a subscriber that was already running at
once (Fast DDS 2.14's own defaults lose that first answer about 4 times in 10 and then wait for
the next periodic announcement, up to 3 s; see fastdds_participant.xml)."""
from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from virtual_kc.ros import discovery
from virtual_kc.ros.discovery import (GRACE_WITH_PROFILE_S, GRACE_WITHOUT_PROFILE_S, PROFILE, PROFILES_ENV,
                                      configure_discovery, plan_discovery)

HELPERS = Path(__file__).parent / "helpers"


def test_profile_applies_by_default_and_sets_the_variable(tmp_path):
    env = {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}
    setup = configure_discovery(env, cwd=tmp_path)
    assert setup.profile_applied and setup.grace_s == GRACE_WITH_PROFILE_S
    assert env[PROFILES_ENV] == str(PROFILE)
    assert configure_discovery({}, cwd=tmp_path).profile_applied  # no RMW named: Fast DDS, Jazzy's default


@pytest.mark.parametrize("env, cwd_file, why", [
    ({PROFILES_ENV: "/etc/my_fastdds.xml"}, False, "your profile"),
    ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, False, "not Fast DDS"),
    ({discovery.OPT_OUT_ENV: "0"}, False, discovery.OPT_OUT_ENV),
    ({}, True, discovery.CWD_PROFILES_FILE),
])
def test_users_own_configuration_wins(tmp_path, env, cwd_file, why):
    if cwd_file:
        (tmp_path / discovery.CWD_PROFILES_FILE).write_text("<profiles/>")
    before = dict(env)
    setup = configure_discovery(env, cwd=tmp_path)
    assert not setup.profile_applied and why in setup.reason
    assert setup.grace_s == GRACE_WITHOUT_PROFILE_S
    assert env == before  # nothing set


def test_cwd_profile_ignored_when_fastdds_skips_it(tmp_path):
    (tmp_path / discovery.CWD_PROFILES_FILE).write_text("<profiles/>")
    assert plan_discovery({"SKIP_DEFAULT_XML": "1"}, cwd=tmp_path).profile_applied


def test_no_discovery_no_grace(tmp_path):
    setup = plan_discovery({"ROS_AUTOMATIC_DISCOVERY_RANGE": "off"}, cwd=tmp_path)
    assert not setup.profile_applied and setup.grace_s == 0


def test_profile_is_a_default_participant_profile_that_makes_builtin_writers_async():
    root = ET.parse(PROFILE).getroot()
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    parts = root.findall("p:participant", ns)
    assert len(parts) == 1 and parts[0].get("is_default_profile") == "true"
    tc = parts[0].find("p:rtps/p:throughputController", ns)
    # both set (Fast DDS reads a controller only then), and never a real limit
    assert int(tc.find("p:bytesPerPeriod", ns).text) >= 2**31
    assert int(tc.find("p:periodMillisecs", ns).text) >= 1
    assert len(list(parts[0].iter())) == 5  # participant, rtps, controller and its two values: nothing else


@pytest.mark.ros
@pytest.mark.slow
def test_new_participant_discovers_a_running_subscriber_at_once(ros_env):
    """60 joins in turn against a subscriber that was already running. This checks the race is
    (nearly) gone, not a speed target. With the profile a join matched within about 0.45 s here,
    except about 1 in 200 (the sender thread can still send before the receivers listen; then
    up to 3 s); with Fast DDS's defaults about 1 in 6 took over 1.5 s. At most 2 of 60 over 1.5 s:
    with the profile that fails about 1 time in 2,000; without it, it passes about 1 time in 800."""
    topic = "/vkc_test/discovery"
    sub = subprocess.Popen([sys.executable, str(HELPERS / "ros_subscriber.py"), topic, "1000000",
                            "--timeout-s", "60"], env=ros_env, stdin=subprocess.DEVNULL,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert sub.stdout.readline().strip() == "READY"
        probe = subprocess.run([sys.executable, str(HELPERS / "discovery_probe.py"), topic, "60"],
                               env=ros_env, capture_output=True, text=True, timeout=120)
        assert probe.returncode == 0, probe.stderr
        got = json.loads(probe.stdout.strip().splitlines()[-1])
    finally:
        sub.kill()
        sub.communicate(timeout=10)
    assert got["profile_applied"]
    times = got["match_s"]
    assert len(times) == 60 and min(times) >= 0, times
    assert sum(t > 1.5 for t in times) <= 2, times
