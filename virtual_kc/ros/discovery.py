"""How the rig and replay join the ROS graph so that subscribers started before them match quickly.

A subscriber that was already running (a test bench, ``ros2 topic echo``) must discover the rig's
publishers before the rig exits, or it gets nothing of a run that lasts two seconds. With Fast DDS
2.14 (Jazzy's default RMW) that often takes up to 3 s: a new participant sends its first
announcement before it listens, the old participant's immediate answer is lost, and the new one
learns of the old one only at the old one's next periodic announcement (every 3 s).
``fastdds_participant.xml`` (next to this file) makes the discovery writers asynchronous, which
narrows that window from about 1 start in 3 to about 1 in 200 (measured:
``python -m benchmarks --only discovery`` and tests/test_discovery.py).

:func:`configure_discovery` applies it by pointing ``FASTRTPS_DEFAULT_PROFILES_FILE`` at it, before
``rclpy.init()``, unless the user configures Fast DDS themselves or runs another RMW; the returned
:class:`DiscoverySetup` says what was done and how long the rig stays in the graph at least
(``grace_s``). No rclpy here: this decides and sets one environment variable.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, MutableMapping

#: The Fast DDS 2.x variable naming a default XML profiles file (read once per process, when
#: the first participant is created).
PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: The file Fast DDS also loads from the working directory unless SKIP_DEFAULT_XML=1.
CWD_PROFILES_FILE = "DEFAULT_FASTRTPS_PROFILES.xml"
PROFILE = Path(__file__).with_name("fastdds_participant.xml")
FASTDDS_RMWS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")
#: Set to 0 to run with Fast DDS's defaults (then the longer grace applies).
OPT_OUT_ENV = "VIRTUAL_KC_FASTDDS_PROFILE"

#: Minimum time in the graph with the profile: participant discovery then takes at most about
#: 0.45 s here, except about 1 join in 200 (the race is narrowed, not closed: up to 3 s then);
#: the rest covers one lost endpoint-discovery packet (Fast DDS resends after 1 s). A bench that
#: must get every step starts the rig with --wait-for-subscribers.
GRACE_WITH_PROFILE_S = 1.5
#: Without it: the old participant's next periodic announcement (Fast DDS: every 3 s) plus the
#: endpoint exchange that follows (measured 1.2 to 3.4 s after joining, here).
GRACE_WITHOUT_PROFILE_S = 3.3


@dataclass(frozen=True)
class DiscoverySetup:
    """What :func:`configure_discovery` decided."""

    profile_applied: bool
    reason: str
    grace_s: float

    def describe(self) -> str:
        what = f"Fast DDS profile {PROFILE.name} applied" if self.profile_applied else \
            "Fast DDS defaults"
        return f"{what} ({self.reason}); stays in the ROS graph at least {self.grace_s:g} s"


def plan_discovery(env: Mapping[str, str], cwd: Path | str | None = None) -> DiscoverySetup:
    """Decide, from the environment and working directory, whether the profile applies."""

    cwd = Path(os.getcwd() if cwd is None else cwd)
    rmw = env.get("RMW_IMPLEMENTATION", "").strip()
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() == "OFF":
        return DiscoverySetup(False, "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: no discovery", 0.0)
    if env.get(OPT_OUT_ENV, "").strip() == "0":
        return DiscoverySetup(False, f"{OPT_OUT_ENV}=0", GRACE_WITHOUT_PROFILE_S)
    if rmw and rmw not in FASTDDS_RMWS:
        return DiscoverySetup(False, f"RMW_IMPLEMENTATION={rmw} is not Fast DDS",
                              GRACE_WITHOUT_PROFILE_S)
    if env.get(PROFILES_ENV, "").strip():
        return DiscoverySetup(False, f"{PROFILES_ENV} is set: your profile is used",
                              GRACE_WITHOUT_PROFILE_S)
    if env.get("SKIP_DEFAULT_XML", "").strip() != "1" and (cwd / CWD_PROFILES_FILE).is_file():
        return DiscoverySetup(False, f"{CWD_PROFILES_FILE} in {cwd} is used",
                              GRACE_WITHOUT_PROFILE_S)
    if not PROFILE.is_file():  # a broken install: say so rather than fail the run
        return DiscoverySetup(False, f"{PROFILE} is missing", GRACE_WITHOUT_PROFILE_S)
    return DiscoverySetup(True, "no Fast DDS profile of your own", GRACE_WITH_PROFILE_S)


def configure_discovery(env: MutableMapping[str, str] | None = None,
                        cwd: Path | str | None = None) -> DiscoverySetup:
    """:func:`plan_discovery`, and set ``FASTRTPS_DEFAULT_PROFILES_FILE`` when the profile applies.

    Call it before ``rclpy.init()``: Fast DDS reads the variable once, at the first participant."""

    env = os.environ if env is None else env
    setup = plan_discovery(env, cwd)
    if setup.profile_applied:
        env[PROFILES_ENV] = str(PROFILE)
    return setup
