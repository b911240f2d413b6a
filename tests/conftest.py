"""Shared test set-up.

Runs at import, before any test module (and so before any ``import rclpy``): every test run gets
its own ROS domain, restricted to this host, so parallel runs and other ROS graphs on the machine
cannot see each other's topics. Set ``VKC_TEST_DOMAIN_ID`` to force a domain.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def _pick_domain_id() -> str:
    forced = os.environ.get("VKC_TEST_DOMAIN_ID", "").strip()
    if forced:
        if not forced.isdigit() or not 0 <= int(forced) <= 232:
            raise pytest.UsageError(f"VKC_TEST_DOMAIN_ID must be an integer 0..232, got {forced!r}")
        return forced
    # 1..101: avoids 0 (the default domain of every ROS 2 install) and stays far below the
    # Fast DDS port limit (domain <= 232); derived from the pid so concurrent runs differ.
    return str(1 + os.getpid() % 101)


ROS_DOMAIN_ID = _pick_domain_id()
os.environ["ROS_DOMAIN_ID"] = ROS_DOMAIN_ID
# Jazzy: ROS_AUTOMATIC_DISCOVERY_RANGE replaces the deprecated ROS_LOCALHOST_ONLY.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
# the rig's own Fast DDS set-up (virtual_kc.ros.discovery) is what the tests check, not a profile
# of the machine's
for _var in ("FASTRTPS_DEFAULT_PROFILES_FILE", "VIRTUAL_KC_FASTDDS_PROFILE"):
    os.environ.pop(_var, None)
os.environ.setdefault("PYTHONUNBUFFERED", "1")

# SIGINT as in a terminal, however the suite was started: a background job of a script (`make
# test &`, a CI step run so) inherits SIGINT ignored, and so would every process a test starts,
# which would make the Ctrl-C tests (exit 130, files closed) fail for a reason that is not
# theirs. A Python handler here is reset to the default by exec in every child.
import signal as _signal  # noqa: E402

if _signal.getsignal(_signal.SIGINT) is _signal.SIG_IGN:
    _signal.signal(_signal.SIGINT, _signal.default_int_handler)

# Hypothesis: `make test` (and so CI) draws the same examples on every run (derandomized, no
# example database), so a clean clone passes or fails the same way each time; `make fuzz` explores
# (random draws, VKC_FUZZ_SCALE times as many examples) to find new failures, which then become
# plain regression tests. Choose with VKC_HYPOTHESIS_PROFILE=repeatable|explore.
from hypothesis import settings as _hypothesis_settings  # noqa: E402

_hypothesis_settings.register_profile("repeatable", derandomize=True, database=None)
_hypothesis_settings.register_profile("explore", derandomize=False)
_hypothesis_settings.load_profile(os.environ.get("VKC_HYPOTHESIS_PROFILE", "repeatable"))


def pytest_configure(config):
    config.addinivalue_line("markers", "ros: needs a working ROS 2 (rclpy + RMW) and spawns nodes")
    config.addinivalue_line("markers", "slow: takes more than a few seconds (still run by make test)")


def pytest_report_header(config):
    return (f"ROS_DOMAIN_ID={ROS_DOMAIN_ID} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
            f"RMW_IMPLEMENTATION=rmw_fastrtps_cpp python={sys.executable}")


@pytest.fixture
def ros_env() -> dict:
    """Environment for ROS subprocesses: this run's domain, localhost only, Fast DDS."""
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT
