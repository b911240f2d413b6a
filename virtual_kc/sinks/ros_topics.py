"""The rig's ROS 2 interface without the messages: topic names under the namespace, frames, QoS profiles, the step and command clocks, and the per-model publish context (topic layout), REP-103 units."""
from __future__ import annotations

import functools
import re
import threading
import time
from dataclasses import dataclass
from typing import Any, Iterable, Sequence
from virtual_kc.sinks.mcap_ros2 import QosSpec


FRAME_ID = "vehicle"


LOAD_FRAME = "load_point"


FRAMES = {
    FRAME_ID: "vehicle frame (GRS): X forward, Y left, Z up, origin at the front axle centre",
    LOAD_FRAME: "origin at the load's current application point (marker ns 'load', points[0]), "
                "axes parallel to the vehicle frame",
    "bushing/<name>": "bushing local frame at the deformed bushing (side A axes; origin = marker "
                      "ns 'bushings')",
}


DEFAULT_NAMESPACE = "/virtual_kc"


DEFAULT_PERIOD_NS = 1_000_000  # 1 ms per step when the run is not paced


SETUP_TOPIC = "setup"


STATUS_TOPIC = "status"


STEP_STATUS = "virtual_kc/step"


ROW_STATUS = "virtual_kc/row"


HARDWARE_ID = "virtual_kc"


SETUP_QOS = QosSpec(reliability="reliable", durability="transient_local", history="keep_last",
                    depth=1)


_NAME_RE = re.compile(r"[^A-Za-z0-9_]")


STEP_HISTORY_MAX = 1000
"""The most steps a per-step topic keeps for a late-joining transient-local subscriber. Each kept
step costs its messages on every topic (about 16 kB a step on the paper's corner), so a run of
10,000 steps kept whole grew the rig by 150 MB; capped, memory stays flat. Every step of any
length of run is in the MCAP recording; ``--wait-for-subscribers`` makes a live reader miss none."""


def step_qos(n_steps: int | None) -> QosSpec:
    """QoS of the per-step topics for a run of ``n_steps`` steps: reliable, transient local, keep
    last ``n_steps`` up to :data:`STEP_HISTORY_MAX` (unknown: that many)."""
    depth = STEP_HISTORY_MAX if n_steps is None or n_steps < 1 else min(int(n_steps), STEP_HISTORY_MAX)
    return QosSpec(reliability="reliable", durability="transient_local", history="keep_last", depth=int(depth))


#: The live rig (``rig --live``): the command topic and the per-step topics' history depth.
COMMAND_TOPIC = "command"


COMMAND_STATUS = "virtual_kc/command"


LIVE_DEPTH = 1000  # 1 s of answers at 1 kHz: bounded memory, a short stall of a reader loses nothing


def live_qos(depth: int = LIVE_DEPTH) -> QosSpec:
    """QoS of the live rig's per-step topics and of its command subscription: reliable, transient
    local (a transient-local reader matches too, and a late one gets the last ``depth`` answers),
    keep last ``depth`` (memory stays flat however long the session runs)."""
    return QosSpec(reliability="reliable", durability="transient_local", history="keep_last",
                   depth=int(depth))


def command_qos(depth: int = LIVE_DEPTH) -> QosSpec:
    """QoS of the command subscription: reliable, volatile (any reliable publisher matches),
    keep last ``depth``."""
    return QosSpec(reliability="reliable", durability="volatile", history="keep_last",
                   depth=int(depth))


def safe_name(name: str) -> str:
    """A bushing or rod name as a ROS name token: characters outside [A-Za-z0-9_] become ``_``,
    and a leading digit gets a ``_`` prefix."""
    s = _NAME_RE.sub("_", str(name)) or "_"
    return "_" + s if s[0].isdigit() else s


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the rig: relative name, ``pkg/msg/Type`` and offered QoS."""

    name: str
    msgtype: str
    qos: QosSpec


def topic_specs(bushing_names: Iterable[str], rod_names: Iterable[str],
                n_steps: int | None = None, *, axle_wheels: Sequence[str] = (),
                element_ns: Sequence[tuple] = (), **_layout: Any) -> list[TopicSpec]:
    """Every topic the rig publishes, in a fixed order (relative names).

    On an axle (``axle_wheels``: its wheel names) each wheel has its own namespace:
    ``<wheel>/wheel/pose``, ``<wheel>/wheel/channels``, and its elements' ``<wheel>/bushings/<name>``
    and ``<wheel>/spring_rods/<name>`` (``element_ns``: (element, wheel) pairs); elements of no
    wheel (an anti-roll bar) keep ``bushings/<name>``; ``axle/channels`` carries the channels of
    no wheel (roll, bar, rack, spring rods) and every input. Extra layout keywords are ignored, so
    ``topic_specs(**layout_of_model(model))`` works."""
    q = step_qos(n_steps)
    specs = [TopicSpec(SETUP_TOPIC, "std_msgs/msg/String", SETUP_QOS),
             TopicSpec(STATUS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", q)]
    if axle_wheels:
        for w in axle_wheels:
            specs += [TopicSpec(f"{w}/wheel/pose", "geometry_msgs/msg/PoseStamped", q),
                      TopicSpec(f"{w}/wheel/channels", "sensor_msgs/msg/JointState", q)]
        specs.append(TopicSpec("axle/channels", "sensor_msgs/msg/JointState", q))
    else:
        specs += [TopicSpec("wheel/pose", "geometry_msgs/msg/PoseStamped", q),
                  TopicSpec("wheel/channels", "sensor_msgs/msg/JointState", q)]
    specs.append(TopicSpec("load", "geometry_msgs/msg/WrenchStamped", q))
    bushing_plan, rod_plan = topic_plan(tuple(bushing_names), tuple(rod_names), tuple(map(tuple, element_ns)))
    specs += [TopicSpec(topic, "geometry_msgs/msg/WrenchStamped", q) for _, topic, _ in bushing_plan]
    specs += [TopicSpec(topic, "sensor_msgs/msg/JointState", q) for _, topic in rod_plan]
    specs.append(TopicSpec("geometry", "visualization_msgs/msg/MarkerArray", q))
    return specs


def join_topic(namespace: str, relative: str) -> str:
    """``/ns`` + ``rel`` -> ``/ns/rel`` (no remapping; the node resolves real names)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{relative}"


class StepClock:
    """``stamp_ns(index) = t0 + index * period_ns``; ``t0`` is fixed at the first use (or given).

    One clock per run, shared by the publisher and the recorder so that they stamp alike.
    """

    def __init__(self, period_ns: int = DEFAULT_PERIOD_NS, t0_ns: int | None = None) -> None:
        if int(period_ns) < 1:
            raise ValueError(f"period_ns must be >= 1, got {period_ns}")
        self.period_ns = int(period_ns)
        self._t0 = None if t0_ns is None else int(t0_ns)
        self._lock = threading.Lock()

    @classmethod
    def for_rate(cls, rate_hz: float | None) -> "StepClock":
        """Period ``1/rate`` s, or 1 ms when ``rate_hz`` is None or 0 (unpaced)."""
        if not rate_hz:
            return cls(DEFAULT_PERIOD_NS)
        return cls(max(1, round(1e9 / float(rate_hz))))

    @property
    def t0_ns(self) -> int:
        with self._lock:
            if self._t0 is None:
                self._t0 = time.time_ns()
            return self._t0

    @property
    def started(self) -> bool:
        return self._t0 is not None

    def stamp_ns(self, index: int) -> int:
        return self.t0_ns + int(index) * self.period_ns


class CommandClock(StepClock):
    """The live rig's clock: step ``index`` is stamped with the ``header.stamp`` of the command it
    answers (:meth:`set` before the step's messages are made); ``t0`` is the session start."""

    KEEP = 64  # stamps remembered (the sinks ask for the step being written only)

    def __init__(self) -> None:
        super().__init__(DEFAULT_PERIOD_NS, time.time_ns())
        self._stamps: dict[int, int] = {}

    def set(self, index: int, stamp_ns: int) -> None:
        self._stamps[int(index)] = int(stamp_ns)
        if len(self._stamps) > self.KEEP:
            del self._stamps[next(iter(self._stamps))]

    def stamp_ns(self, index: int) -> int:
        stamp = self._stamps.get(int(index))
        return super().stamp_ns(index) if stamp is None else stamp


@functools.lru_cache(maxsize=16)
def topic_plan(bushing_names: tuple, rod_names: tuple, element_ns: tuple = ()) -> tuple:
    """Per bushing ``(name, topic, frame_id)`` and per rod ``(name, topic)``, in model order
    (an axle's wheel elements under their wheel's namespace, see :func:`topic_specs`)."""
    ns = {e: f"{w}/" for e, w in element_ns}
    return (tuple((b, f"{ns.get(b, '')}bushings/{safe_name(b)}", f"bushing/{safe_name(b)}")
                  for b in bushing_names),
            tuple((r, f"{ns.get(r, '')}spring_rods/{safe_name(r)}") for r in rod_names))
