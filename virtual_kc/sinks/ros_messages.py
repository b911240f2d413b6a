"""The one mapping from a :class:`~virtual_kc.kc.stream.StepRecord` to ROS 2 messages.

Used by the live publisher (:mod:`virtual_kc.sinks.ros_sink`) and by the MCAP recorder
(:mod:`virtual_kc.sinks.mcap_sink`), so that a recording holds exactly what the rig publishes.

Units and frame
---------------
SI per REP-103: m, rad, N, N*m. The StepRecord's mm, deg and N*mm are converted here and only
here. Every pose and point is in the vehicle frame of the paper, ``frame_id = "vehicle"`` (X
forward, Y left, Z up, origin at the front axle centre; REP-103 body convention). PyPI has no
``tf2_msgs``, so no TF is published: frames are carried in the headers (see :data:`FRAMES`).

Topics (relative to the node namespace, default ``/virtual_kc``)
-----------------------------------------------------------------
=========================  ==================================  ===================================
``wheel/pose``             geometry_msgs/msg/PoseStamped       wheel centre (m) and carrier
                                                               orientation (quaternion of
                                                               ``StepRecord.wheel_rotation``)
``wheel/channels``         sensor_msgs/msg/JointState          ``name[]``/``position[]``: every
                                                               K&C channel and swept input, SI,
                                                               SI unit in the name (``dX_m``,
                                                               ``dCamber_rad``, ``input/Fy_N``)
``load``                   geometry_msgs/msg/WrenchStamped     applied load, frame ``load_point``
``bushings/<name>``        geometry_msgs/msg/WrenchStamped     reaction on side A, frame
                                                               ``bushing/<name>`` (local axes)
``spring_rods/<name>``     sensor_msgs/msg/JointState          one prismatic "joint": position =
                                                               axial deformation (m), effort =
                                                               axial force (N), both + compression
``geometry``               visualization_msgs/msg/MarkerArray  deformed suspension (true scale)
``status``                 diagnostic_msgs/msg/DiagnosticArray ``virtual_kc/step`` (solver) and
                                                               ``virtual_kc/row`` (the CSV row)
``setup``                  std_msgs/msg/String                 YAML: resolved model and sequence
=========================  ==================================  ===================================

Stamps
------
All messages of one step carry the same ``header.stamp``:
``stamp = t0 + index * period`` where ``t0`` is the run's stamp origin (wall-clock time, UNIX
epoch, taken once per run when the first stamp is needed: after ``--wait-for-subscribers``) and
``period = 1/rate`` with ``--rate``, else 1 ms (:data:`DEFAULT_PERIOD_NS`). Stamps are thus a
step counter on a time axis, not the solve time; the MCAP uses them as log time, so ``replay``
reproduces the pacing. The ``setup`` message is stamped ``t0``.

Failed steps
------------
NaN or inf is never published. A step that did not converge, or has any non-finite value, is
published on ``status`` only (level ERROR, the solver message and the CSV row, whose strings may
read ``nan``); the other topics skip that step.

Validity warnings
-----------------
A converged step with validity warnings (``StepRecord.warnings``, see
:mod:`virtual_kc.kc.validity`) is published as any other, with level WARN on ``status``: the
message is the solver's followed by ``; outside the model's validity (N): <reasons>``. The
``virtual_kc/step`` KeyValue ``warnings`` holds the reasons joined by ``"; "`` (empty for none),
as does the row's ``warnings`` column.

QoS
---
Per-step topics: reliable, transient local, keep-last with a depth of the run's number of steps
(keep-all when unknown), so a subscriber present from the start receives every step, and a
transient-local subscriber that comes later (``--hold``) still gets the history including the
last state. ``setup``: reliable, transient local, depth 1 (latched).
"""
from __future__ import annotations

import contextlib
import contextvars
import functools
import math
import re
import threading
import time
import types
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from virtual_kc.kc.validity import SEPARATOR as WARNING_SEPARATOR, STATUS_MARK
from virtual_kc.model.quaternions import _quat_from_matrix, _quat_mul
from virtual_kc.signals import hold_signals  # noqa: F401 - re-exported for the sinks
from virtual_kc.sinks.mcap_ros2 import QosSpec

__all__ = [
    "DEFAULT_NAMESPACE", "DEFAULT_PERIOD_NS", "FRAME_ID", "FRAMES", "LOAD_FRAME", "ROW_STATUS",
    "STEP_STATUS", "SETUP_QOS", "SETUP_TOPIC", "STATUS_TOPIC", "PublishContext", "StepClock",
    "TopicSpec", "current_context", "hold_signals", "layout_of_model", "row_of_step", "safe_name", "setup_message",
    "setup_text", "si", "stamp_msg", "step_messages", "step_qos", "topic_specs", "use_context",
]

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

_MM = 1e-3
_FORCE_ARROW_M_PER_N = 1e-4  # 0.1 mm per N, as the Rerun view
_NAME_RE = re.compile(r"[^A-Za-z0-9_]")


def step_qos(n_steps: int | None) -> QosSpec:
    """QoS of the per-step topics for a run of ``n_steps`` steps (None: unknown -> keep all)."""
    if n_steps is None or n_steps < 1:
        return QosSpec(reliability="reliable", durability="transient_local", history="keep_all",
                       depth=1000)
    return QosSpec(reliability="reliable", durability="transient_local", history="keep_last",
                   depth=int(n_steps))


def safe_name(name: str) -> str:
    """A bushing or rod name as a ROS name token: characters outside [A-Za-z0-9_] become ``_``,
    and a leading digit gets a ``_`` prefix."""
    s = _NAME_RE.sub("_", str(name)) or "_"
    return "_" + s if s[0].isdigit() else s


# ------------------------------------------------------------------------------------------------
# topics
# ------------------------------------------------------------------------------------------------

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
    bushing_plan, rod_plan = _topic_plan(tuple(bushing_names), tuple(rod_names), tuple(element_ns))
    specs += [TopicSpec(topic, "geometry_msgs/msg/WrenchStamped", q) for _, topic, _ in bushing_plan]
    specs += [TopicSpec(topic, "sensor_msgs/msg/JointState", q) for _, topic in rod_plan]
    specs.append(TopicSpec("geometry", "visualization_msgs/msg/MarkerArray", q))
    return specs


def join_topic(namespace: str, relative: str) -> str:
    """``/ns`` + ``rel`` -> ``/ns/rel`` (no remapping; the node resolves real names)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{relative}"


# ------------------------------------------------------------------------------------------------
# stamps and the per-run context shared by the live publisher and the recorder
# ------------------------------------------------------------------------------------------------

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


@dataclass
class PublishContext:
    """What the publisher and the recorder of one run must agree on.

    ``topic_names`` maps relative names to the names the node really uses (after namespace and
    remapping); a missing entry is ``join_topic(namespace, relative)``.
    """

    namespace: str = DEFAULT_NAMESPACE
    frame_id: str = FRAME_ID
    clock: StepClock = field(default_factory=StepClock)
    topic_names: dict = field(default_factory=dict)

    _cache: tuple = field(default=(None, None), repr=False)
    _serialized: tuple = field(default=(None, None), repr=False)

    def topic(self, relative: str) -> str:
        return self.topic_names.get(relative) or join_topic(self.namespace, relative)

    def messages_for(self, step: Any, **layout: Any) -> list[tuple[str, Any]]:
        """``step_messages`` of ``step`` stamped by this run's clock, computed once per step and
        shared by every sink of the run (so the recorder holds the very messages published)."""
        key = (id(step), int(step.index), _layout_key(layout))
        cached_key, cached = self._cache
        if cached_key == key:
            return cached
        msgs = step_messages(step, stamp=stamp_msg(self.clock.stamp_ns(int(step.index))),
                             frame_id=self.frame_id, **layout)
        self._cache = (key, msgs)
        self._serialized = (None, None)
        return msgs

    def serialized_for(self, step: Any, **layout: Any) -> list[tuple[str, str, bytes]]:
        """``[(relative_topic, msgtype, cdr_bytes), ...]`` of :meth:`messages_for`, serialized
        once: the live topics and the recording carry the same bytes (rclpy's serializer leaves
        padding bytes uninitialised, so two serializations of one message may differ there)."""
        from rclpy.serialization import serialize_message

        from virtual_kc.sinks.msgdefs import msgtype_name

        msgs = self.messages_for(step, **layout)
        key, data = self._serialized
        if key is not None and key is self._cache[1]:
            return data
        data = [(rel, msgtype_name(m), serialize_message(m)) for rel, m in msgs]
        self._serialized = (msgs, data)
        return data


def _layout_key(layout: Mapping) -> tuple:
    """A hashable, by-value key of ``step_messages`` keyword arguments (lists become tuples)."""
    return tuple(sorted((k, tuple(v) if isinstance(v, (list, tuple)) else v)
                        for k, v in layout.items()))


_CONTEXT: contextvars.ContextVar[PublishContext | None] = contextvars.ContextVar(
    "virtual_kc_publish_context", default=None)


def current_context() -> PublishContext | None:
    """The context set by :func:`use_context` (the rig sets it around ``run_sequence``)."""
    return _CONTEXT.get()


@contextlib.contextmanager
def use_context(ctx: PublishContext) -> Iterator[PublishContext]:
    token = _CONTEXT.set(ctx)
    try:
        yield ctx
    finally:
        _CONTEXT.reset(token)


@functools.lru_cache(maxsize=None)
def _msg() -> types.SimpleNamespace:
    """The message classes, imported once (on first use: importing this module needs no ROS)."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3, Wrench, WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import ColorRGBA, Header
    from visualization_msgs.msg import Marker, MarkerArray

    return types.SimpleNamespace(**{k: v for k, v in locals().items()})


def stamp_msg(stamp_ns: int):
    stamp_ns = int(stamp_ns)
    return _msg().Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


# ------------------------------------------------------------------------------------------------
# units
# ------------------------------------------------------------------------------------------------

def si(key: str, value: float) -> tuple[str, float]:
    """A config-unit key/value (unit in the key) as SI: ``_mm`` -> ``_m`` (x 1e-3), ``_Nmm`` ->
    ``_Nm`` (x 1e-3), ``_deg`` -> ``_rad``; ``_N``, ``_Nm``, unit-less keys are unchanged."""
    v = float(value)
    if key.endswith("_Nmm"):
        return key[:-4] + "_Nm", v * _MM
    if key.endswith("_mm"):
        return key[:-3] + "_m", v * _MM
    if key.endswith("_deg"):
        return key[:-4] + "_rad", math.radians(v)
    return key, v


def _finite(*arrays: Any) -> bool:
    for a in arrays:
        arr = np.asarray(a, dtype=float)
        if not np.all(np.isfinite(arr)):
            return False
    return True


def step_is_publishable(step: Any) -> bool:
    """Converged and every value that goes on a topic finite."""
    if not step.converged:
        return False
    values = [list(step.channels.values()), list(step.inputs.values()), step.wheel_centre_mm,
              step.wheel_rotation, step.load_point_mm, step.load_force_N, step.load_moment_Nmm]
    values += [v for v in step.hardpoints_mm.values()]
    for b in step.bushings.values():
        values += [b.position_mm, b.force_local_N, b.moment_local_Nmm]
    for r in step.spring_rods.values():
        values += [r.axial_force_N, r.axial_deformation_mm, r.end1_mm, r.end2_mm]
    try:
        # one isfinite over everything (the values are scalars, 3-vectors and 3x3 matrices)
        flat = np.concatenate([np.asarray(v, dtype=float).reshape(-1) for v in values])
    except (TypeError, ValueError):
        return False
    return bool(np.isfinite(flat).all())


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def row_of_step(step: Any) -> dict | None:
    """The CSV row of the run pipeline (``virtual_kc.kc.rows.row_of``), or None if unavailable."""
    try:
        from virtual_kc.kc.rows import row_of
    except ImportError:
        return None
    return row_of(step)


# ------------------------------------------------------------------------------------------------
# the mapping
# ------------------------------------------------------------------------------------------------

def layout_of_model(model: Any) -> dict:
    """Keyword arguments of :func:`step_messages` (and :func:`topic_specs`) that come from the model.

    An axle adds ``axle_wheels`` (its wheel names) and ``element_ns`` ((element, wheel) pairs of
    the elements that belong to a wheel), which put each wheel's topics in its namespace."""
    out = {"bushing_names": [b.name for b in model.bushings],
           "rod_names": [r.name for r in model.spring_rods],
           "wheel_radius_m": float(model.wheel.radius_mm) * _MM,
           "wheel_width_m": float(model.wheel.width_mm) * _MM}
    if getattr(model, "is_axle", False):
        out["axle_wheels"] = [w.name for w in model.wheels]
        out["element_ns"] = [(k, v) for k, v in model.element_wheel.items() if v]
    return out


def _header(stamp, frame_id):
    return _msg().Header(stamp=stamp, frame_id=frame_id)


def _quat_xyzw(matrix: Any) -> np.ndarray:
    return np.array(_quat_from_matrix(matrix))


# The wheel marker: a cylinder (axis = local Z) turned onto the carrier's Y axis (the spin
# axis), i.e. composed with a rotation of -90 deg about X.
_Z_TO_Y = (-math.sin(math.pi / 4.0), 0.0, 0.0, math.cos(math.pi / 4.0))


def _point(p_m: Any):
    return _msg().Point(x=float(p_m[0]), y=float(p_m[1]), z=float(p_m[2]))


def _vector(v: Any):
    return _msg().Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _color(r: float, g: float, b: float, a: float = 1.0):
    return _msg().ColorRGBA(r=r, g=g, b=b, a=a)


def _wrench(header, force_N: Any, torque_Nm: Any):
    M = _msg()
    return M.WrenchStamped(header=header, wrench=M.Wrench(force=_vector(force_N),
                                                          torque=_vector(torque_Nm)))


@functools.lru_cache(maxsize=64)
def _si_key(key: str) -> tuple[str, int]:
    """``si`` of a key: the SI key and the conversion (0 none, 1 x 1e-3, 2 deg -> rad)."""
    if key.endswith("_Nmm"):
        return key[:-4] + "_Nm", 1
    if key.endswith("_mm"):
        return key[:-3] + "_m", 1
    if key.endswith("_deg"):
        return key[:-4] + "_rad", 2
    return key, 0


def _si_value(kind: int, value: Any) -> float:
    v = float(value)
    return v * _MM if kind == 1 else math.radians(v) if kind == 2 else v


@functools.lru_cache(maxsize=16)
def _topic_plan(bushing_names: tuple, rod_names: tuple, element_ns: tuple = ()) -> tuple:
    """Per bushing ``(name, topic, frame_id)`` and per rod ``(name, topic)``, in model order
    (an axle's wheel elements under their wheel's namespace, see :func:`topic_specs`)."""
    ns = {e: f"{w}/" for e, w in element_ns}
    return (tuple((b, f"{ns.get(b, '')}bushings/{safe_name(b)}", f"bushing/{safe_name(b)}")
                  for b in bushing_names),
            tuple((r, f"{ns.get(r, '')}spring_rods/{safe_name(r)}") for r in rod_names))


@functools.lru_cache(maxsize=16)
def _link_plan(keys: tuple, rod_names: tuple) -> tuple:
    """The ``links`` LINE_LIST as indices into the hardpoints (keys ``"body/point"``): each body
    that is not a rod, its points in order; 2 points: one line, more: a closed loop."""
    bodies: dict[str, list[int]] = {}
    for j, key in enumerate(keys):
        bodies.setdefault(key.split("/", 1)[0], []).append(j)
    rods = set(rod_names)
    out: list[int] = []
    for body, idx in bodies.items():
        if body in rods:
            continue
        if len(idx) == 2:
            out += [idx[0], idx[1]]
        elif len(idx) > 2:
            for i in range(len(idx)):
                out += [idx[i], idx[(i + 1) % len(idx)]]
    return tuple(out)


def status_message(step: Any, *, stamp, n_steps: int | None = None, row: Mapping | None = None,
                   publishable: bool | None = None):
    """``status``: DiagnosticArray with ``virtual_kc/step`` and (if known) ``virtual_kc/row``."""
    M = _msg()
    DiagnosticArray, DiagnosticStatus, KeyValue = M.DiagnosticArray, M.DiagnosticStatus, M.KeyValue

    ok = step_is_publishable(step) if publishable is None else publishable
    progress = f"{int(step.index) + 1}/{n_steps}" if n_steps else str(int(step.index) + 1)
    values = [("index", int(step.index)), ("label", step.label), ("phase", step.phase),
              ("converged", bool(step.converged)), ("published", ok),
              ("iterations", int(step.iterations)), ("substeps", int(step.substeps)),
              ("residual_N", float(step.residual_N)), ("residual_Nmm", float(step.residual_Nmm)),
              ("load_fraction", float(step.load_fraction)),
              ("equilibrium_error", float(step.equilibrium_error)),
              ("solve_ms", float(step.solve_ms)), ("progress", progress)]
    warnings = tuple(getattr(step, "warnings", ()) or ())
    warn_text = WARNING_SEPARATOR.join(str(w) for w in warnings)
    values.append(("warnings", warn_text))
    if not ok:
        message = step.message or ("not converged" if not step.converged else "non-finite values")
        if step.converged:
            message = f"non-finite values; {message}"
        level = DiagnosticStatus.ERROR
    else:
        message = step.message or "converged"
        level = DiagnosticStatus.OK
        if warnings:  # converged, but outside the range where the model means something
            message = f"{message}{STATUS_MARK}{len(warnings)}): {warn_text}"
            level = DiagnosticStatus.WARN
    statuses = [DiagnosticStatus(level=level, name=STEP_STATUS, message=str(message),
                                 hardware_id=HARDWARE_ID,
                                 values=[KeyValue(key=k, value=_fmt(v)) for k, v in values])]
    if row is not None:
        statuses.append(DiagnosticStatus(
            level=level, name=ROW_STATUS, message=str(step.label), hardware_id=HARDWARE_ID,
            values=[KeyValue(key=str(k), value=str(v)) for k, v in row.items()]))
    return DiagnosticArray(header=_header(stamp, ""), status=statuses)


def _geometry(step: Any, header, rod_names: Sequence[str], bushing_names: Sequence[str],
               wheel_radius_m: float, wheel_width_m: float):
    M = _msg()
    Marker, Point, Pose, Quaternion, Vector3 = M.Marker, M.Point, M.Pose, M.Quaternion, M.Vector3

    def points_of(arr: np.ndarray) -> list:
        return [Point(x=x, y=y, z=z) for x, y, z in arr.reshape(-1, 3).tolist()]

    def marker(ns: str, mtype: int, scale: tuple, color, points=(), pose=None) -> Marker:
        return Marker(header=header, ns=ns, id=0, type=mtype, action=Marker.ADD,
                      pose=pose or Pose(orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                      scale=Vector3(x=scale[0], y=scale[1], z=scale[2]), color=color,
                      points=points, frame_locked=False)

    hp_keys = tuple(step.hardpoints_mm)
    hp = points_of(np.array([np.asarray(v, dtype=float).reshape(3)
                             for v in step.hardpoints_mm.values()]).reshape(-1, 3) * _MM)
    links = [hp[j] for j in _link_plan(hp_keys, tuple(rod_names))]
    rod_arr = [np.asarray(e, dtype=float).reshape(3) * _MM
               for name in rod_names if (r := step.spring_rods.get(name)) is not None
               for e in (r.end1_mm, r.end2_mm)]
    rod_pts = points_of(np.array(rod_arr)) if rod_arr else []
    bush_arr = [np.asarray(step.bushings[b].position_mm, dtype=float).reshape(3) * _MM
                for b in bushing_names if b in step.bushings]
    bush_pts = points_of(np.array(bush_arr)) if bush_arr else []

    # The wheel: a cylinder (axis = local Z) turned onto the carrier's Y axis (the spin axis).
    def wheel_pose_of(centre_mm, rotation):
        q = _quat_mul(_quat_from_matrix(rotation), _Z_TO_Y)
        return Pose(position=_point(np.asarray(centre_mm, dtype=float) * _MM),
                    orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
    wheel_pose = wheel_pose_of(step.wheel_centre_mm, step.wheel_rotation)
    p_load = np.asarray(step.load_point_mm, dtype=float) * _MM
    f_load = np.asarray(step.load_force_N, dtype=float)
    markers = [
        marker("links", Marker.LINE_LIST, (0.006, 0.0, 0.0), _color(0.27, 0.51, 0.86), links),
        marker("spring_rods", Marker.LINE_LIST, (0.012, 0.0, 0.0), _color(1.0, 0.55, 0.0), rod_pts),
        marker("hardpoints", Marker.SPHERE_LIST, (0.015, 0.015, 0.015), _color(0.92, 0.92, 0.92),
               hp),
        marker("bushings", Marker.SPHERE_LIST, (0.025, 0.025, 0.025), _color(0.86, 0.24, 0.78),
               bush_pts),
        marker("wheel", Marker.CYLINDER, (2 * wheel_radius_m, 2 * wheel_radius_m, wheel_width_m),
               _color(0.24, 0.24, 0.24, 0.5), pose=wheel_pose),
        marker("load", Marker.ARROW, (0.006, 0.012, 0.02), _color(0.16, 0.75, 0.27),
               points_of(np.array([p_load, p_load + f_load * _FORCE_ARROW_M_PER_N]))),
    ]
    wheels = getattr(step, "wheels", None) or {}
    if len(wheels) > 1:  # an axle: every wheel, one marker id each (the first is the one above)
        for k, st in enumerate(list(wheels.values())[1:], start=1):
            m = marker("wheel", Marker.CYLINDER, (2 * wheel_radius_m, 2 * wheel_radius_m, wheel_width_m),
                       _color(0.24, 0.24, 0.24, 0.5), pose=wheel_pose_of(st.centre_mm, st.rotation))
            m.id = k
            markers.append(m)
    return M.MarkerArray(markers=markers)


def step_messages(step: Any, *, stamp, frame_id: str = FRAME_ID, bushing_names: Sequence[str],
                  rod_names: Sequence[str], n_steps: int | None = None,
                  wheel_radius_m: float = 0.32, wheel_width_m: float = 0.205,
                  row: Mapping | None | bool = True, axle_wheels: Sequence[str] = (),
                  element_ns: Sequence[tuple] = ()) -> list[tuple[str, Any]]:
    """The messages of one step as ``[(relative_topic, msg), ...]`` (see the module docstring).

    Args:
        step: a StepRecord (config units).
        stamp: ``builtin_interfaces/Time`` or integer nanoseconds; every header gets it.
        frame_id: the vehicle frame's name.
        bushing_names, rod_names: the model's bushings and spring rods, in model order: they fix
            the topic set (a name missing from the step is skipped).
        n_steps: the run's number of steps (for ``progress``).
        wheel_radius_m, wheel_width_m: size of the wheel marker.
        axle_wheels, element_ns: an axle's wheel names and (element, wheel) pairs: per-wheel
            topics (see :func:`topic_specs`).
        row: the CSV row (``row_of(step)``) for ``virtual_kc/row``; True (default) computes it
            with ``virtual_kc.kc.rows.row_of``; None/False leaves the row status out.

    Returns the ``status`` first; a step that is not publishable (not converged or not finite)
    yields the ``status`` only.
    """
    M = _msg()
    if isinstance(stamp, int):
        stamp = stamp_msg(stamp)
    if row is True:
        row = row_of_step(step)
    elif row is False:
        row = None
    ok = step_is_publishable(step)
    out: list[tuple[str, Any]] = [
        (STATUS_TOPIC, status_message(step, stamp=stamp, n_steps=n_steps, row=row, publishable=ok))]
    if not ok:
        return out
    hdr = _header(stamp, frame_id)

    def pose_of(centre_mm, rotation):
        q = _quat_from_matrix(rotation)
        return M.PoseStamped(header=hdr, pose=M.Pose(
            position=_point(np.asarray(centre_mm, dtype=float) * _MM),
            orientation=M.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))

    def channels_msg(items, with_inputs=True):
        names, values = [], []
        for k, v in items:
            k2, kind = _si_key(str(k))
            names.append(k2)
            values.append(_si_value(kind, v))
        if with_inputs:
            for k, v in step.inputs.items():
                k2, kind = _si_key(str(k))
                names.append(f"input/{k2}")
                values.append(_si_value(kind, v))
        # velocity and effort: 0.0 (quasi-static). Not left empty: rclpy's serializer pads a
        # message that ends in an empty float64[] by 8 bytes, which strict CDR readers reject.
        zeros = [0.0] * len(values)
        return M.JointState(header=hdr, name=names, position=values, velocity=zeros, effort=list(zeros))

    if axle_wheels:  # per wheel: its pose and its channels (without the wheel prefix)
        taken = set()
        for w in axle_wheels:
            st = step.wheels[w]
            out.append((f"{w}/wheel/pose", pose_of(st.centre_mm, st.rotation)))
            pre = f"{w}."
            mine = [(k[len(pre):], v) for k, v in step.channels.items() if k.startswith(pre)]
            taken.update(pre + k for k, _ in mine)
            out.append((f"{w}/wheel/channels", channels_msg(mine, with_inputs=False)))
        out.append(("axle/channels", channels_msg([(k, v) for k, v in step.channels.items() if k not in taken])))
    else:
        out.append(("wheel/pose", pose_of(step.wheel_centre_mm, step.wheel_rotation)))
        out.append(("wheel/channels", channels_msg(step.channels.items())))

    out.append(("load", _wrench(_header(stamp, LOAD_FRAME), step.load_force_N,
                                np.asarray(step.load_moment_Nmm, dtype=float) * _MM)))
    bushing_plan, rod_plan = _topic_plan(tuple(bushing_names), tuple(rod_names), tuple(map(tuple, element_ns)))
    for b, topic, frame in bushing_plan:
        s = step.bushings.get(b)
        if s is None:
            continue
        out.append((topic, _wrench(_header(stamp, frame), s.force_local_N,
                                   np.asarray(s.moment_local_Nmm, dtype=float) * _MM)))
    for r, topic in rod_plan:
        s = step.spring_rods.get(r)
        if s is None:
            continue
        out.append((topic, M.JointState(
            header=hdr, name=[str(r)], position=[float(s.axial_deformation_mm) * _MM],
            velocity=[0.0], effort=[float(s.axial_force_N)])))
    out.append(("geometry", _geometry(step, hdr, rod_names, bushing_names, wheel_radius_m,
                                      wheel_width_m)))
    return out


# ------------------------------------------------------------------------------------------------
# setup
# ------------------------------------------------------------------------------------------------

def _text_of(obj: Any) -> str | None:
    """The YAML text of a model or sequence object (or of a path / str given as such)."""
    if obj is None:
        return None
    if isinstance(obj, str):
        return obj
    for attr in ("source_text", "resolved_yaml", "text", "yaml_text"):
        v = getattr(obj, attr, None)
        if isinstance(v, str) and v:
            return v
    for meth in ("to_yaml", "dump_yaml", "as_yaml"):
        f = getattr(obj, meth, None)
        if callable(f):
            return f()
    return None


def _file_of(obj: Any) -> str:
    for attr in ("file", "path", "source_file"):
        v = getattr(obj, attr, None)
        if v:
            return str(v)
    return ""


def setup_text(model: Any, sequence: Any, extra: Mapping | None = None) -> str:
    """The ``setup`` YAML: version, frame, units and the resolved model and sequence YAML."""
    import yaml

    from virtual_kc import __version__

    data = {"virtual_kc": __version__, "frame_id": FRAME_ID,
            "units": "SI (m, rad, N, N*m), REP-103",
            "model_file": _file_of(model), "sequence_file": _file_of(sequence)}
    data.update(dict(extra or {}))
    data["model_yaml"] = _text_of(model) or ""
    data["sequence_yaml"] = _text_of(sequence) or ""
    try:  # the rig and the recorder of one run ask for the same text: dump it once
        key = tuple(data.items())
        hash(key)
    except TypeError:
        key = None
    text = _SETUP_TEXTS.get(key) if key is not None else None
    if text is not None:
        return text

    class _Dumper(yaml.SafeDumper):
        pass

    def _str(dumper, value):  # multi-line texts as literal blocks, readable in `ros2 topic echo`
        style = "|" if "\n" in value and not value[:1].isspace() else None
        return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)

    _Dumper.add_representer(str, _str)
    text = yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100000)
    if key is not None:
        if len(_SETUP_TEXTS) >= 8:
            _SETUP_TEXTS.clear()
        _SETUP_TEXTS[key] = text
    return text


_SETUP_TEXTS: dict = {}


def setup_message(text: str):
    from std_msgs.msg import String

    return String(data=text)
