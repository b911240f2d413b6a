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
``wheel/pose``             geometry_msgs/msg/PoseStamped       wheel centre (m) and wheel
                                                               orientation (quaternion of
                                                               ``StepRecord.wheel_rotation``:
                                                               Y = the spin axis)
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
:mod:`virtual_kc.analysis.validity`) is published as any other, with level WARN on ``status``: the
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
import types
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from virtual_kc.analysis.validity import SEPARATOR as WARNING_SEPARATOR, STATUS_MARK
from virtual_kc.model.quaternions import quat_from_matrix, quat_mul
from virtual_kc.signals import hold_signals  # noqa: F401 - re-exported for the sinks
from .ros_topics import COMMAND_STATUS, COMMAND_TOPIC, CommandClock, DEFAULT_NAMESPACE, DEFAULT_PERIOD_NS, FRAMES, FRAME_ID, HARDWARE_ID, LIVE_DEPTH, LOAD_FRAME, ROW_STATUS, SETUP_QOS, SETUP_TOPIC, STATUS_TOPIC, STEP_HISTORY_MAX, STEP_STATUS, StepClock, TopicSpec, command_qos, join_topic, live_qos, safe_name, step_qos, topic_specs, topic_plan
from .ros_setup import setup_message, setup_text

__all__ = [
    "COMMAND_STATUS", "COMMAND_TOPIC", "CommandClock", "LIVE_DEPTH", "command_qos",
    "command_status_message", "live_qos",
    "DEFAULT_NAMESPACE", "DEFAULT_PERIOD_NS", "FRAME_ID", "FRAMES", "LOAD_FRAME", "ROW_STATUS",
    "STEP_STATUS", "SETUP_QOS", "SETUP_TOPIC", "STATUS_TOPIC", "PublishContext", "StepClock",
    "TopicSpec", "current_context", "hold_signals", "layout_of_model", "pose_parts", "row_of_step", "safe_name",
    "setup_message",
    "setup_text", "si", "stamp_msg", "step_messages", "step_qos", "STEP_HISTORY_MAX", "topic_specs", "use_context",
]


_MM = 1e-3
_FORCE_ARROW_M_PER_N = 1e-4  # 0.1 mm per N, as the Rerun view


# ------------------------------------------------------------------------------------------------
# topics
# ------------------------------------------------------------------------------------------------


# ------------------------------------------------------------------------------------------------
# stamps and the per-run context shared by the live publisher and the recorder
# ------------------------------------------------------------------------------------------------


@dataclass
class PublishContext:
    """What the publisher and the recorder of one run must agree on.

    ``topic_names`` maps relative names to the names the node really uses (after namespace and
    remapping); a missing entry is ``join_topic(namespace, relative)``. ``geometry_period_ns``:
    0 puts ``geometry`` in every step; else only in a step stamped at least this long after the
    last step that had it (the live rig: the bulky markers at a lower rate, decided once per step
    for every sink from the stamps, so the recording holds what was published).
    """

    namespace: str = DEFAULT_NAMESPACE
    frame_id: str = FRAME_ID
    clock: StepClock = field(default_factory=StepClock)
    topic_names: dict = field(default_factory=dict)
    geometry_period_ns: int = 0
    _geometry: tuple = field(default=(None, None, True), repr=False)  # (index, last stamp, decision)

    _cache: tuple = field(default=(None, None), repr=False)  # (key, step_parts)
    _rendered: dict = field(default_factory=dict, repr=False)  # "messages"/"cdr" -> (parts, value)

    def topic(self, relative: str) -> str:
        return self.topic_names.get(relative) or join_topic(self.namespace, relative)

    def parts_for(self, step: Any, **layout: Any) -> list:
        """:func:`step_parts` of ``step`` stamped by this run's clock, computed once per step and
        shared by every sink of the run (so the recorder holds the very messages published)."""
        key = (id(step), int(step.index), _layout_key(layout))
        cached_key, cached = self._cache
        if cached_key == key:
            return cached
        stamp_ns = self.clock.stamp_ns(int(step.index))
        geometry = True
        if self.geometry_period_ns > 0:  # decided once per step: every sink gets the same
            index, last, decided = self._geometry
            if index == int(step.index):
                geometry = decided
            else:
                geometry = last is None or abs(stamp_ns - last) >= self.geometry_period_ns
                self._geometry = (int(step.index), stamp_ns if geometry else last, geometry)
        parts = step_parts(step, stamp=stamp_ns, frame_id=self.frame_id, geometry=geometry, **layout)
        self._cache = (key, parts)
        return parts

    def _render(self, what: str, step: Any, layout: Mapping, render):
        parts = self.parts_for(step, **layout)
        done = self._rendered.get(what)
        if done is not None and done[0] is parts:
            return done[1]
        value = render(parts)
        self._rendered[what] = (parts, value)
        return value

    def messages_for(self, step: Any, **layout: Any) -> list[tuple[str, Any]]:
        """``step_messages`` of ``step`` (of :meth:`parts_for`), made once per step."""
        return self._render("messages", step, layout,
                            lambda parts: [(t, part_message(k, d)) for t, k, d in parts])

    def serialized_poses(self, index: int, wheel_centre_mm, wheel_rotation, wheels: Mapping,
                         **layout: Any) -> list[tuple[str, str, bytes]]:
        """The CDR of :func:`pose_parts` for step ``index`` (stamped by this run's clock): the
        bytes :meth:`serialized_for` gives the same poses in the whole step."""
        from virtual_kc.sinks.cdr import encode_parts

        return encode_parts(pose_parts(wheel_centre_mm, wheel_rotation, wheels, stamp=self.clock.stamp_ns(int(index)),
                                       frame_id=self.frame_id, **layout))

    def serialized_for(self, step: Any, only: frozenset | None = None,
                       **layout: Any) -> list[tuple[str, str, bytes]]:
        """``[(relative_topic, msgtype, cdr_bytes), ...]`` of :meth:`parts_for`, encoded once
        (:mod:`virtual_kc.sinks.cdr`, no message objects): the live topics and the recording
        carry the same bytes. ``only`` (a subset of ``wheel/pose``, ``wheel/channels``): those
        alone, made before the rest (the encoding is deterministic: the same bytes as in the
        whole step's)."""
        from virtual_kc.sinks.cdr import encode_parts

        if only is not None:
            stamp_ns = self.clock.stamp_ns(int(step.index))
            return encode_parts(step_parts(step, stamp=stamp_ns, frame_id=self.frame_id, only=only,
                                           **layout))
        return self._render("cdr", step, layout, encode_parts)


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


_PUBLISHABLE: tuple = ((), False)  # (what the last answer was of, the answer)


def step_is_publishable(step: Any) -> bool:
    """Converged and every value that goes on a topic finite.

    The answer for the last step's values is remembered (by the identity of the objects it
    looked at: a record ``dataclasses.replace`` made with another compliance shares them), so
    the sinks of a run and the live rig's early topics check a step once."""
    global _PUBLISHABLE
    if not step.converged:
        return False
    of = (step.channels, step.inputs, step.wheel_centre_mm, step.wheel_rotation, step.load_point_mm,
          step.load_force_N, step.load_moment_Nmm, step.hardpoints_mm, step.bushings, step.spring_rods)
    last, answer = _PUBLISHABLE
    if len(last) == len(of) and all(a is b for a, b in zip(last, of)):
        return answer
    answer = _is_publishable(step)
    _PUBLISHABLE = (of, answer)
    return answer


def _is_publishable(step: Any) -> bool:
    try:
        isfinite = math.isfinite
        if not (all(map(isfinite, step.channels.values())) and all(map(isfinite, step.inputs.values()))):
            return False
        arrays = [step.wheel_centre_mm, step.wheel_rotation, step.load_point_mm, step.load_force_N,
                  step.load_moment_Nmm]
        arrays += step.hardpoints_mm.values()
        for b in step.bushings.values():
            arrays += (b.position_mm, b.force_local_N, b.moment_local_Nmm)
        for r in step.spring_rods.values():
            arrays += (r.axial_force_N, r.axial_deformation_mm, r.end1_mm, r.end2_mm)
        # one isfinite over everything (the values are scalars, 3-vectors and 3x3 matrices)
        flat = np.concatenate(arrays, axis=None, dtype=float)  # axis=None: each flattened in C
        return bool(np.isfinite(flat).all())
    except (TypeError, ValueError):
        return False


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
    return np.array(quat_from_matrix(matrix))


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


_INPUT_KEY = "\x00input/"  # an input's key in _si_plan: "input/" + its SI name (no channel has a NUL)


@functools.lru_cache(maxsize=64)
def _si_plan(keys: tuple) -> tuple:
    """The SI names and conversions (:func:`_si_key`) of a JointState's keys (the same every
    step); a key ``_INPUT_KEY + name`` is the input ``name``, published as ``input/<SI name>``."""
    names, kinds = [], []
    for k in keys:
        if k.startswith(_INPUT_KEY):
            k2, kind = _si_key(str(k[len(_INPUT_KEY):]))
            k2 = f"input/{k2}"
        else:
            k2, kind = _si_key(str(k))
        names.append(k2)
        kinds.append(kind)
    return tuple(names), tuple(kinds)


def _si_value(kind: int, value: Any) -> float:
    v = float(value)
    return v * _MM if kind == 1 else math.radians(v) if kind == 2 else v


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


def _status_parts(step: Any, n_steps: int | None, row: Mapping | None, ok: bool) -> list:
    """``status`` as plain data: ``[(level, name, message, hardware_id, [(key, text), ...])]``."""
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
        level = LEVEL_ERROR
    else:
        message = step.message or "converged"
        level = LEVEL_OK
        if warnings:  # converged, but outside the range where the model means something
            message = f"{message}{STATUS_MARK}{len(warnings)}): {warn_text}"
            level = LEVEL_WARN
    statuses = [(level, STEP_STATUS, str(message), HARDWARE_ID, [(k, _fmt(v)) for k, v in values])]
    if row is not None:
        items = list(row.items())
        if {*map(type, row), *map(type, row.values())} != {str}:  # a row of row_of is all str
            items = [(str(k), str(v)) for k, v in items]
        statuses.append((level, ROW_STATUS, str(step.label), HARDWARE_ID, items))
    return statuses


LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus OK, WARN and ERROR


def status_message(step: Any, *, stamp, n_steps: int | None = None, row: Mapping | None = None,
                   publishable: bool | None = None):
    """``status``: DiagnosticArray with ``virtual_kc/step`` and (if known) ``virtual_kc/row``."""
    ok = step_is_publishable(step) if publishable is None else publishable
    if isinstance(stamp, int):
        stamp = stamp_msg(stamp)
    return _status_msg(_stamp_pair(stamp), _status_parts(step, n_steps, row, ok))


def _stamp_pair(stamp) -> tuple[int, int]:
    """A ``builtin_interfaces/Time`` or integer nanoseconds as ``(sec, nanosec)`` (None: zero)."""
    if stamp is None:
        return 0, 0
    if isinstance(stamp, int):
        return stamp // 1_000_000_000, stamp % 1_000_000_000
    return int(stamp.sec), int(stamp.nanosec)


_QUAT: tuple = (None, None)  # (matrix, its quaternion): the wheel's, asked by its pose and by its marker


def _quat_of(matrix: Any) -> tuple:
    """``quat_from_matrix(matrix)``, remembered for the last matrix object (a step's wheel
    rotation is turned into a quaternion once, not once per topic)."""
    global _QUAT
    last, q = _QUAT
    if last is not matrix:
        q = quat_from_matrix(matrix)
        _QUAT = (matrix, q)
    return q


def _geometry_parts(step: Any, rod_names: Sequence[str], bushing_names: Sequence[str],
                    wheel_radius_m: float, wheel_width_m: float) -> list:
    """``geometry`` as plain data: per marker ``(ns, type, pose, scale, rgba, points)``, ``pose``
    ``None`` (identity) or ``(position, xyzw)``, ``points`` an (N, 3) float array in m."""
    hp_keys = tuple(step.hardpoints_mm)
    hp = np.array(list(step.hardpoints_mm.values()), dtype=float)  # (N, 3) when each is a 3-vector
    if hp.shape != (len(hp_keys), 3):
        hp = np.array([np.asarray(v, dtype=float).reshape(3) for v in step.hardpoints_mm.values()])
    hp = hp.reshape(-1, 3) * _MM
    links = hp[list(_link_plan(hp_keys, tuple(rod_names)))].reshape(-1, 3)
    rod_arr = [np.asarray(e, dtype=float).reshape(3) * _MM
               for name in rod_names if (r := step.spring_rods.get(name)) is not None
               for e in (r.end1_mm, r.end2_mm)]
    bush_arr = [np.asarray(step.bushings[b].position_mm, dtype=float).reshape(3) * _MM
                for b in bushing_names if b in step.bushings]
    # The wheel: a cylinder (axis = local Z) turned onto the carrier's Y axis (the spin axis).
    def wheel_pose_of(centre_mm, rotation):
        return np.asarray(centre_mm, dtype=float) * _MM, quat_mul(_quat_of(rotation), _Z_TO_Y)
    wheel_pose = wheel_pose_of(step.wheel_centre_mm, step.wheel_rotation)
    p_load = np.asarray(step.load_point_mm, dtype=float) * _MM
    f_load = np.asarray(step.load_force_N, dtype=float)
    none = np.zeros((0, 3))
    markers = [
        ("links", MARKER_LINE_LIST, None, (0.006, 0.0, 0.0), (0.27, 0.51, 0.86, 1.0), links),
        ("spring_rods", MARKER_LINE_LIST, None, (0.012, 0.0, 0.0), (1.0, 0.55, 0.0, 1.0),
         np.array(rod_arr).reshape(-1, 3) if rod_arr else none),
        ("hardpoints", MARKER_SPHERE_LIST, None, (0.015, 0.015, 0.015), (0.92, 0.92, 0.92, 1.0), hp),
        ("bushings", MARKER_SPHERE_LIST, None, (0.025, 0.025, 0.025), (0.86, 0.24, 0.78, 1.0),
         np.array(bush_arr).reshape(-1, 3) if bush_arr else none),
        ("wheel", MARKER_CYLINDER, wheel_pose, (2 * wheel_radius_m, 2 * wheel_radius_m, wheel_width_m),
         (0.24, 0.24, 0.24, 0.5), none),
        ("load", MARKER_ARROW, None, (0.006, 0.012, 0.02), (0.16, 0.75, 0.27, 1.0),
         np.array([p_load, p_load + f_load * _FORCE_ARROW_M_PER_N])),
    ]
    wheels = getattr(step, "wheels", None) or {}
    if len(wheels) > 1:  # an axle: every wheel (the first is the one above), each under its name
        for name, st in list(wheels.items())[1:]:
            markers.append((f"wheel/{name}", MARKER_CYLINDER, wheel_pose_of(st.centre_mm, st.rotation),
                            (2 * wheel_radius_m, 2 * wheel_radius_m, wheel_width_m), (0.24, 0.24, 0.24, 0.5), none))
    return markers


# visualization_msgs/Marker types
MARKER_ARROW, MARKER_CYLINDER, MARKER_LINE_LIST, MARKER_SPHERE_LIST = 0, 3, 5, 7


def _pose_part(topic: str, stamp: tuple, frame_id: str, centre_mm, rotation) -> tuple:
    """The ``pose`` part of a wheel: its centre (mm -> m) and carrier orientation."""
    q = _quat_of(rotation)
    c = np.asarray(centre_mm, dtype=float) * _MM
    return (topic, "pose", (stamp, frame_id, (float(c[0]), float(c[1]), float(c[2])), tuple(float(v) for v in q)))


def pose_parts(wheel_centre_mm, wheel_rotation, wheels: Mapping, *, stamp, frame_id: str = FRAME_ID,
               axle_wheels: Sequence[str] = (), **_layout: Any) -> list:
    """The wheel pose parts alone, as :func:`step_parts` makes them (the same values give the
    same parts, so the same bytes): ``wheel/pose`` of a single corner (``wheel_centre_mm``,
    ``wheel_rotation``), or ``<wheel>/wheel/pose`` of each of an axle's ``axle_wheels`` (their
    :class:`~virtual_kc.solver.result.WheelState` in ``wheels``). The live rig publishes them
    as soon as a command's equilibrium is found and checked, before the rest of its record is
    made; the other layout keywords are accepted and ignored."""
    stamp = _stamp_pair(stamp)
    if axle_wheels:
        return [_pose_part(f"{w}/wheel/pose", stamp, frame_id, wheels[w].centre_mm, wheels[w].rotation)
                for w in axle_wheels]
    return [_pose_part("wheel/pose", stamp, frame_id, wheel_centre_mm, wheel_rotation)]


def step_parts(step: Any, *, stamp, frame_id: str = FRAME_ID, bushing_names: Sequence[str],
               rod_names: Sequence[str], n_steps: int | None = None,
               wheel_radius_m: float = 0.32, wheel_width_m: float = 0.205,
               row: Mapping | None | bool = True, geometry: bool = True,
               only: frozenset | None = None, axle_wheels: Sequence[str] = (),
               element_ns: Sequence[tuple] = ()) -> list:
    """The messages of one step as plain data, ``[(relative_topic, kind, data), ...]``: the one
    mapping of a StepRecord to the rig's messages (units, frames, names, order), rendered as
    message objects by :func:`step_messages` and as CDR bytes by :mod:`virtual_kc.sinks.cdr`.

    ``kind`` and ``data`` (``stamp`` = ``(sec, nanosec)``; every float a Python float):
    ``"status"``: ``(stamp, [(level, name, message, hardware_id, [(key, text)])])``;
    ``"pose"``: ``(stamp, frame, (x, y, z), (qx, qy, qz, qw))``;
    ``"joints"``: ``(stamp, frame, names, position, velocity, effort)``;
    ``"wrench"``: ``(stamp, frame, force, torque)``;
    ``"markers"``: ``(stamp, frame, [marker parts of _geometry_parts])``.
    Arguments as :func:`step_messages`; ``only``: just these of the wheel topics (``wheel/pose``,
    ``wheel/channels``; an axle's ``<wheel>/wheel/...``: the live rig sends them first, see
    ``PublishContext.serialized_for``)."""
    stamp = _stamp_pair(stamp)
    ok = step_is_publishable(step)
    out: list = []
    if only is None:
        if row is True:
            row = row_of_step(step)
        elif row is False:
            row = None
        out.append((STATUS_TOPIC, "status", (stamp, _status_parts(step, n_steps, row, ok))))
    if not ok:
        return out
    def pose_part(topic, centre_mm, rotation):
        return _pose_part(topic, stamp, frame_id, centre_mm, rotation)

    def joints_part(topic, items, with_inputs=True):
        keys, vals = [], []
        for k, v in items:
            keys.append(k)
            vals.append(v)
        if with_inputs:
            inputs = step.inputs
            keys += [_INPUT_KEY + k for k in inputs]
            vals += inputs.values()
        names, kinds = _si_plan(tuple(keys))
        names = list(names)
        values = [v if kind == 0 else v * _MM if kind == 1 else math.radians(v)
                  for kind, v in zip(kinds, map(float, vals))]  # as _si_value, one pass
        # velocity and effort: 0.0 (quasi-static). Not left empty: rclpy's serializer pads a
        # message that ends in an empty float64[] by 8 bytes, which strict CDR readers reject.
        zeros = [0.0] * len(values)
        return (topic, "joints", (stamp, frame_id, names, values, zeros, list(zeros)))

    if axle_wheels:  # per wheel: its pose and its channels (without the wheel prefix)
        taken = set()
        for w in axle_wheels:
            st = step.wheels[w]
            out.append(pose_part(f"{w}/wheel/pose", st.centre_mm, st.rotation))
            pre = f"{w}."
            mine = [(k[len(pre):], v) for k, v in step.channels.items() if k.startswith(pre)]
            taken.update(pre + k for k, _ in mine)
            out.append(joints_part(f"{w}/wheel/channels", mine, with_inputs=False))
        out.append(joints_part("axle/channels", [(k, v) for k, v in step.channels.items() if k not in taken]))
    else:
        out.append(pose_part("wheel/pose", step.wheel_centre_mm, step.wheel_rotation))
        out.append(joints_part("wheel/channels", step.channels.items()))
    if only is not None:
        return [p for p in out if p[0] in only]
    moment = np.asarray(step.load_moment_Nmm, dtype=float) * _MM
    out.append(("load", "wrench", (stamp, LOAD_FRAME, _floats3(step.load_force_N), _floats3(moment))))
    bushing_plan, rod_plan = topic_plan(tuple(bushing_names), tuple(rod_names), tuple(map(tuple, element_ns)))
    for b, topic, frame in bushing_plan:
        st = step.bushings.get(b)
        if st is None:
            continue
        out.append((topic, "wrench", (stamp, frame, _floats3(st.force_local_N),
                                      _floats3(np.asarray(st.moment_local_Nmm, dtype=float) * _MM))))
    for r, topic in rod_plan:
        st = step.spring_rods.get(r)
        if st is None:
            continue
        out.append((topic, "joints", (stamp, frame_id, [str(r)], [float(st.axial_deformation_mm) * _MM],
                                      [0.0], [float(st.axial_force_N)])))
    if geometry:
        out.append(("geometry", "markers", (stamp, frame_id, _geometry_parts(
            step, rod_names, bushing_names, wheel_radius_m, wheel_width_m))))
    return out


def _floats3(v: Any) -> tuple:
    return float(v[0]), float(v[1]), float(v[2])


def _time(stamp: tuple):
    return _msg().Time(sec=stamp[0], nanosec=stamp[1])


def _status_msg(stamp: tuple, statuses: list):
    M = _msg()
    DiagnosticStatus, KeyValue = M.DiagnosticStatus, M.KeyValue
    return M.DiagnosticArray(header=_header(_time(stamp), ""), status=[
        DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hw,
                         values=[KeyValue(key=k, value=v) for k, v in values])
        for level, name, message, hw, values in statuses])


def _markers_msg(header, markers: list):
    M = _msg()
    Marker, Point, Pose, Quaternion, Vector3 = M.Marker, M.Point, M.Pose, M.Quaternion, M.Vector3
    out = []
    for ns, mtype, pose, scale, rgba, points in markers:
        if pose is None:
            pose_msg = Pose(orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
        else:
            q = pose[1]
            pose_msg = Pose(position=_point(pose[0]), orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
        out.append(Marker(header=header, ns=ns, id=0, type=mtype, action=Marker.ADD, pose=pose_msg,
                          scale=Vector3(x=scale[0], y=scale[1], z=scale[2]), color=_color(*rgba),
                          points=[Point(x=x, y=y, z=z) for x, y, z in np.asarray(points).tolist()]
                          if pose is None else (),  # a posed marker (the wheel) has no points
                          frame_locked=False))
    return M.MarkerArray(markers=out)


def part_message(kind: str, data: tuple):
    """The message object of one :func:`step_parts` entry."""
    M = _msg()
    if kind == "status":
        return _status_msg(*data)
    stamp, frame = _time(data[0]), data[1]
    hdr = _header(stamp, frame)
    if kind == "pose":
        p, q = data[2], data[3]
        return M.PoseStamped(header=hdr, pose=M.Pose(position=M.Point(x=p[0], y=p[1], z=p[2]),
                                                     orientation=M.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))
    if kind == "joints":
        return M.JointState(header=hdr, name=data[2], position=data[3], velocity=data[4], effort=data[5])
    if kind == "wrench":
        return _wrench(hdr, data[2], data[3])
    if kind == "markers":
        return _markers_msg(hdr, data[2])
    raise ValueError(f"unknown message part {kind!r}")


def step_messages(step: Any, *, stamp, frame_id: str = FRAME_ID, bushing_names: Sequence[str],
                  rod_names: Sequence[str], n_steps: int | None = None,
                  wheel_radius_m: float = 0.32, wheel_width_m: float = 0.205,
                  row: Mapping | None | bool = True, geometry: bool = True, axle_wheels: Sequence[str] = (),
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
        row: the CSV row (``row_of(step)``) for ``virtual_kc/row``; True (default) computes it
            with ``virtual_kc.kc.rows.row_of``; None/False leaves the row status out.
        geometry: False leaves out the ``geometry`` markers (the live rig sends them at a lower
            rate, see ``PublishContext.geometry_period_ns``).
        axle_wheels, element_ns: an axle's wheel names and (element, wheel) pairs: per-wheel
            topics (see :func:`topic_specs`).

    Returns the ``status`` first; a step that is not publishable (not converged or not finite)
    yields the ``status`` only. The messages are :func:`step_parts` as message objects.
    """
    return [(topic, part_message(kind, data)) for topic, kind, data in
            step_parts(step, stamp=stamp, frame_id=frame_id, bushing_names=bushing_names,
                       rod_names=rod_names, n_steps=n_steps, wheel_radius_m=wheel_radius_m,
                       wheel_width_m=wheel_width_m, row=row, geometry=geometry, axle_wheels=axle_wheels,
                       element_ns=element_ns)]


def command_status_message(*, stamp, message: str, values: Iterable[tuple[str, Any]] = ()):
    """``status`` for a live command that was rejected before any solve (level ERROR, name
    ``virtual_kc/command``, the reason as message; KeyValues such as the command's count)."""
    M = _msg()
    if isinstance(stamp, int):
        stamp = stamp_msg(stamp)
    st = M.DiagnosticStatus(level=M.DiagnosticStatus.ERROR, name=COMMAND_STATUS,
                            message=str(message), hardware_id=HARDWARE_ID,
                            values=[M.KeyValue(key=str(k), value=_fmt(v)) for k, v in values])
    return M.DiagnosticArray(header=_header(stamp, ""), status=[st])


# ------------------------------------------------------------------------------------------------
# setup
# ------------------------------------------------------------------------------------------------


