"""Rerun sink: draws the deformed suspension of every solved step in 3D (rerun-sdk 0.41).

A thin sink over the StepRecord stream (docs/CONTRACT.md). Per step it logs, on one sequence
timeline ``"step"`` (= ``StepRecord.index``):

``suspension/deformed/...``
    the geometry with every deflection multiplied by ``exaggerate`` around the design position,
    ``x_draw = x_design + N * (x_true - x_design)``: links, spring rods (highlighted),
    hardpoints, bushings, the wheel (a wireframe cylinder at its exaggerated pose), the bushing
    reactions and the applied load as arrows.
``suspension/true/...``
    the unexaggerated deformed hardpoints, wheel centre and load point. ``Points3D`` positions are
    float32 in Rerun; the exact float64 values (m) are logged beside them in the component
    ``EXACT_POSITIONS_COMPONENT`` of the same entity.
``channels/<name>``, ``channels/inputs/<name>``, ``solver/<name>``
    every K&C channel, every swept/held input and the solver diagnostics as ``rr.Scalars``.
``log``
    one ``rr.TextLog`` line per step with the label, phase and solver status (level WARN for a
    failed step and for one with validity warnings, whose reasons it lists).

The design geometry is logged once, static and faint, under ``suspension/design/...``; a
``rr.TextDocument`` at ``notes`` and the recording property ``virtual_kc`` state the
magnification and the force-arrow scale.

Units and frame: the vehicle frame of the paper (GRS: X forward, Y left, Z up,
``rr.ViewCoordinates.RIGHT_HAND_Z_UP`` on ``suspension``), logged in metres; the StepRecord's
millimetres are converted at this boundary. Channels keep the unit named in their key.

``read_rrd_points`` reads the points of one entity back from a ``.rrd`` with Rerun's own reader
(``rerun.chunk.RrdReader``), for tests and users.

Batching: the per-step rows are buffered and sent with ``send_columns``, one call per entity for
a batch of steps, instead of about 32 ``log`` calls per step (what is recorded, entity by entity
and step by step, is the same). In ``file`` mode a batch is sent every ``batch_steps`` steps
(default 256) or when its oldest step is ``batch_age_s`` old (default 1 s), and at ``close()``; in
the live modes every step is sent at once. A process killed with SIGKILL thus loses, besides
what Rerun had not written yet, at most one batch of steps of the ``.rrd``.
"""
from __future__ import annotations

import math
import time
from array import array
import uuid
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import chain
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

__all__ = [
    "DesignGeometry",
    "RerunSink",
    "read_rrd_points",
    "EXACT_POSITIONS_COMPONENT",
    "MAIN_CHANNELS",
    "STEP_TIMELINE",
]

Mode = Literal["file", "spawn", "connect", "serve"]
_MODES = ("file", "spawn", "connect", "serve")

STEP_TIMELINE = "step"
"""The one sequence timeline of the recording; its value is ``StepRecord.index``."""

EXACT_POSITIONS_COMPONENT = "exact_positions_m"
"""Float64 copy (m) of the ``Points3D:positions`` under ``suspension/true/...``."""

MAIN_CHANNELS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")
"""Channels that get their own time-series view in the default blueprint."""

ROOT = "suspension"
_MM = 1e-3  # mm -> m

# Drawing style (RGBA); radii are in scene units (m).
_GREY = (150, 150, 150, 90)
_LINK = (70, 130, 220, 255)
_SPRING = (255, 140, 0, 255)
_POINT = (235, 235, 235, 255)
_BUSHING = (220, 60, 200, 255)
_WHEEL = (60, 60, 60, 255)
_BUSHING_FORCE = (230, 50, 50, 255)
_LOAD = (40, 190, 70, 255)
_TRUE = (255, 215, 0, 255)

_SOLVER_SCALARS = ("residual_N", "residual_Nmm", "iterations", "substeps", "solve_ms")

from ..model.quaternions import (  # noqa: F401
    quat_as_rotvec, quat_from_matrix, quat_from_rotvec, quat_inv, quat_matrix, quat_mul)

# The cylinder archetype's axis is its local +Z; the wheel's spin axis is the wheel frame's Y axis
# (StepRecord.wheel_rotation: the declared spin axis, else the carrier's Y axis).
# This maps local +Z onto local +Y (rotation of -90 deg about X).
_Z_TO_Y = quat_from_rotvec((-math.pi / 2.0, 0.0, 0.0))


from ..analysis.geometry import DesignGeometry, vec3  # noqa: E402,F401 - re-exported (rerun-free module)


def _exact_column(points_m: np.ndarray) -> pa.Array:
    flat = pa.array(np.ascontiguousarray(points_m, dtype=np.float64).reshape(-1))
    return pa.FixedSizeListArray.from_arrays(flat, 3)


def _esc(name: str) -> str:
    return rr.escape_entity_path_part(str(name))


class _Rows:
    """The buffered rows of one entity: per component, one list of items per step.

    ``const`` components are the same in every row (logged in every row all the same, as the
    archetype constructor would); ``exact`` holds the float64 copy of the positions.
    """

    __slots__ = ("archetype", "const", "steps", "fields", "exact")

    def __init__(self, archetype: Any, const: Mapping[str, Any], fields: Sequence[str],
                 exact: bool = False) -> None:
        self.archetype = archetype
        self.const = dict(const)
        self.steps: list[int] = []
        self.fields: dict[str, list] = {f: [] for f in fields}
        self.exact: list | None = [] if exact else None

    def columns(self) -> list:
        n = len(self.steps)
        cols: list = []
        for name, rows in self.fields.items():
            cols += self._field_columns(name, rows)
        for name, value in self.const.items():
            cols += self.archetype.columns(**{name: [value] * n})
        if self.exact is not None:
            batch = rr.AnyBatchValue(EXACT_POSITIONS_COMPONENT,
                                     _exact_column(np.concatenate(self.exact)))
            cols.append(rr.ComponentColumn(batch.component_descriptor(), batch,
                                           lengths=[len(r) for r in self.exact]))
        return cols

    def _field_columns(self, name: str, rows: list) -> list:
        """The column(s) of one component: each step's items, partitioned by step."""
        lengths = [len(r) for r in rows]
        if isinstance(rows[0], np.ndarray):
            data: Any = np.concatenate(rows)
        else:
            data = list(chain.from_iterable(rows))
        col = self.archetype.columns(**{name: data})
        return list(col) if all(k == 1 for k in lengths) else list(col.partition(lengths))

    def clear(self) -> None:
        self.steps.clear()
        for rows in self.fields.values():
            rows.clear()
        if self.exact is not None:
            self.exact.clear()


class _StripRows(_Rows):
    """The rows of a line-strip entity whose strips are fixed runs of the drawn hardpoints (the
    links, the spring rods): a step buffers the drawn points (one array) and its labels; the
    batch's strips are cut from all of them at once and sent as one Arrow array (Rerun's own
    conversion takes each strip of each step apart, about 0.05 ms a step).

    ``strips``: per strip, the indices of its points in the drawn points (model order)."""

    __slots__ = ("_take", "_counts")

    def __init__(self, const: Mapping[str, Any], strips: Sequence[np.ndarray]) -> None:
        super().__init__(rr.LineStrips3D, const, ("strips", "labels"))
        self._take = (np.concatenate([np.asarray(i, dtype=np.int64) for i in strips]) if len(strips)
                      else np.zeros(0, dtype=np.int64))  # no such strips: the entity gets no rows
        self._counts = np.array([len(i) for i in strips], dtype=np.int64)

    def _field_columns(self, name: str, rows: list) -> list:
        if name != "strips":
            return super()._field_columns(name, rows)
        n, k = len(rows), len(self._counts)  # rows: each step's drawn points
        # every step's strips one after another, float32 as the component stores them
        points = np.stack(rows)[:, self._take].astype(np.float32).reshape(-1)
        offsets = np.concatenate([[0], np.cumsum(np.tile(self._counts, n))]).astype(np.int32)
        fsl = pa.FixedSizeListArray.from_arrays(pa.array(points, type=pa.float32()), type=_POINT3_TYPE)
        strips = pa.ListArray.from_arrays(pa.array(offsets), fsl, type=_STRIP_TYPE)
        batch = rr.AnyBatchValue(rr.LineStrips3D.descriptor_strips(), strips)
        return [rr.ComponentColumn(rr.LineStrips3D.descriptor_strips(), batch, lengths=[k] * n)]


# the Arrow types of rerun.components.LineStrip3D (a strip: a list of non-null float32 3-vectors)
_POINT3_TYPE = pa.list_(pa.field("item", pa.float32(), nullable=False), 3)
_STRIP_TYPE = pa.list_(pa.field("item", _POINT3_TYPE, nullable=False))


class _ScalarRows:
    """The buffered rows of one scalar series (a channel, an input, a solver figure): the steps
    and the values as machine arrays (8 bytes a value, not a tuple and a float object each;
    a series per channel, ~150 of them, is most of what a batch buffers)."""

    __slots__ = ("steps", "values")

    def __init__(self) -> None:
        self.steps = array("q")
        self.values = array("d")

    def columns(self) -> list:
        return list(rr.Scalars.columns(scalars=np.frombuffer(self.values, dtype=np.float64)))

    def clear(self) -> None:
        self.steps = array("q")
        self.values = array("d")


#: ``file`` mode: send the buffered steps when this many are buffered (or the oldest is
#: ``batch_age_s`` old). Every batch is at least one Rerun chunk per entity (~190), and Rerun's
#: file writer keeps what it knows of every chunk in memory until it writes the footer at close:
#: the memory of a run grows by 2.1 KB a step with 64-step batches, 0.7 KB with 256 and 1.3 KB
#: with 1,024 (larger batches are split into more chunks again and allocate more at a time;
#: measured over 10,000 steps of the double wishbone). The .rrd is smaller too (2.7 MB per 1,000
#: steps instead of 3.4).
FILE_BATCH_STEPS = 256


class RerunSink:
    """Rerun sink over the StepRecord stream; see the module docstring for what is logged.

    mode
        ``"file"`` (``path`` required; the only mode testable without a viewer), ``"spawn"``
        (start a native viewer), ``"connect"`` (to a running viewer at ``address``, a
        ``rerun+http://host:port/proxy`` URL; ``None`` = Rerun's default), ``"serve"`` (serve
        gRPC on ``serve_port``, default 9876; the URL is in ``self.url``; the server stops at
        ``close()``).
    exaggerate
        Magnification N of the deflections in ``suspension/deformed`` (> 0).
    force_scale_mm_per_N
        Arrow length per newton (default 0.1 mm/N, i.e. 1 mm per 10 N).
    design
        The ``DesignGeometry`` to draw and to exaggerate around.
    batch_steps, batch_age_s
        Send the buffered steps when this many are buffered or the oldest is this old (see the
        module docstring). Default: :data:`FILE_BATCH_STEPS` steps and 1 s in ``file`` mode,
        every step otherwise.

    Uses its own ``rr.RecordingStream`` (never the global one), so several sinks can coexist.
    ``close()`` flushes and disconnects, which writes the ``.rrd`` footer; it is idempotent and
    runs on exceptions (``with`` block) so the file always verifies.
    """

    def __init__(
        self,
        *,
        mode: Mode,
        design: DesignGeometry,
        path: str | Path | None = None,
        address: str | None = None,
        exaggerate: float = 20.0,
        application_id: str = "virtual_kc",
        recording_name: str | None = None,
        recording_id: str | None = None,
        force_scale_mm_per_N: float = 0.1,
        serve_port: int | None = None,
        batch_steps: int | None = None,
        batch_age_s: float = 1.0,
    ) -> None:
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
        if mode == "file" and path is None:
            raise ValueError('mode="file" needs a path')
        if not isinstance(design, DesignGeometry):
            raise TypeError(f"design must be a DesignGeometry, got {type(design).__name__}")
        exaggerate = float(exaggerate)
        if not (math.isfinite(exaggerate) and exaggerate > 0.0):
            raise ValueError(f"exaggerate must be a positive finite number, got {exaggerate!r}")
        force_scale_mm_per_N = float(force_scale_mm_per_N)
        if not (math.isfinite(force_scale_mm_per_N) and force_scale_mm_per_N > 0.0):
            raise ValueError(f"force_scale_mm_per_N must be positive, got {force_scale_mm_per_N!r}")
        self.mode: Mode = mode
        self.path = Path(path) if path is not None else None
        self.address = address
        self.serve_port = serve_port
        self.exaggerate = exaggerate
        self.force_scale_m_per_N = force_scale_mm_per_N * _MM
        self.application_id = application_id
        if recording_name is None:
            recording_name = self.path.stem if self.path is not None else "virtual_kc run"
        self.recording_name = recording_name
        self.recording_id = recording_id or str(uuid.uuid4())
        self.design = design
        self.url: str | None = None
        self._rec: rr.RecordingStream | None = None
        self._closed = False

        if batch_steps is None:
            batch_steps = FILE_BATCH_STEPS if mode == "file" else 1
        if int(batch_steps) < 1:
            raise ValueError(f"batch_steps must be >= 1, got {batch_steps!r}")
        self.batch_steps = int(batch_steps)
        self.batch_age_s = float(batch_age_s)

        self._design_m = {k: v * _MM for k, v in design.hardpoints_mm.items()}
        self._bushing_design_m = {k: v * _MM for k, v in design.bushing_design_mm.items()}
        self._keys = list(self._design_m)
        self._index = {k: i for i, k in enumerate(self._keys)}
        self._design_arr = (np.array([self._design_m[k] for k in self._keys], dtype=np.float64)
                            .reshape(-1, 3))
        self._springs = set(design.spring_rods)
        self._rigid = [(n, keys) for n, keys in design.links if n not in self._springs]
        self._spring_links = [(n, keys) for n, keys in design.links if n in self._springs]
        self._rigid_idx = [np.array([self._index[k] for k in keys]) for _, keys in self._rigid]
        self._spring_idx = [np.array([self._index[k] for k in keys])
                            for _, keys in self._spring_links]
        self._wheel_c0 = self._design_m[design.wheel_centre_key]
        # every wheel's design centre (an axle's other wheels after the first)
        self._wheel_c0s = [self._wheel_c0] + [self._design_m[k] for k in design.other_wheel_centre_keys]
        self._wheel_q0 = quat_from_matrix(
            np.eye(3) if design.wheel_rotation_design is None else design.wheel_rotation_design
        )
        self._wheel_q0_inv = quat_inv(self._wheel_q0)
        # Per-step rows, buffered until sent (one send_columns per entity per batch).
        self._rows: dict[str, _Rows | _ScalarRows] = {}
        self._pending = 0
        self._pending_since = 0.0
        self._bushing_cache: tuple | None = None  # (order, design positions or None per row)
        self._entity_names: dict[tuple[str, str], str] = {}
        # (channel names, input names) -> the _ScalarRows of every scalar series of a step, in
        # the order they are logged (a run's steps all have the same names: one lookup a step)
        self._scalar_plans: dict[tuple, list] = {}

    # ------------------------------------------------------------------ lifecycle

    def __enter__(self) -> RerunSink:
        self.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> bool:
        if exc_type is None:
            self.close()
        else:
            # Never mask the original exception with a failure while closing.
            try:
                self.close()
            except Exception as close_error:  # noqa: BLE001
                warnings.warn(f"RerunSink.close() failed after {exc_type.__name__}: {close_error}",
                              RuntimeWarning, stacklevel=2)
        return False

    @property
    def is_open(self) -> bool:
        return self._rec is not None

    def open(self) -> None:
        if self._rec is not None:
            raise RuntimeError("RerunSink is already open")
        if self._closed:
            raise RuntimeError("RerunSink was closed; make a new one")
        rec = rr.RecordingStream(self.application_id, recording_id=self.recording_id)
        # One timeline only: "step". (log_time/log_tick would add wall-clock timelines.)
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        blueprint = self.blueprint()
        if self.mode == "file":
            assert self.path is not None
            self.path.parent.mkdir(parents=True, exist_ok=True)
            rec.save(self.path, default_blueprint=blueprint)
        elif self.mode == "spawn":
            rec.spawn(default_blueprint=blueprint)
        elif self.mode == "connect":
            rec.connect_grpc(self.address, default_blueprint=blueprint)
        else:
            self.url = rec.serve_grpc(grpc_port=self.serve_port, default_blueprint=blueprint)
        self._rec = rec
        try:
            self._log_static()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Flush and disconnect (writes the .rrd footer). Idempotent."""
        rec = self._rec
        if rec is None:
            return
        self._closed = True
        flush_error: Exception | None = None
        try:
            self._send_rows()
            rec.flush()
        except Exception as e:  # noqa: BLE001 - e.g. a gRPC viewer that never answered
            flush_error = e
        finally:
            self._rec = None
            rec.disconnect()
        if flush_error is not None:
            if self.mode == "file":
                raise flush_error
            warnings.warn(f"RerunSink ({self.mode}): data may be incomplete: {flush_error}",
                          RuntimeWarning, stacklevel=2)

    # ------------------------------------------------------------------ layout

    def blueprint(self) -> rrb.Blueprint:
        """3D view (with the text log below it) beside a column of the main channels."""
        series = [rrb.TimeSeriesView(origin=f"channels/{c}", name=c) for c in MAIN_CHANNELS]
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Spatial3DView(origin=ROOT, name="suspension (deflections x"
                                      f"{self.exaggerate:g})"),
                    rrb.TextLogView(origin="log", name="steps"),
                    row_shares=[4, 1],
                ),
                rrb.Vertical(*series),
                column_shares=[3, 2],
            ),
            collapse_panels=False,
        )

    def notes(self) -> str:
        scale_mm_per_kN = self.force_scale_m_per_N / _MM * 1000.0
        return (
            "# virtual_kc K&C run\n\n"
            f"* Frame: GRS (X forward, Y left, Z up), units **m** in 3D.\n"
            f"* `{ROOT}/deformed`: deflections magnified **x{self.exaggerate:g}** around the "
            "design (x_draw = x_design + N (x - x_design)); the wheel rotation is magnified "
            "the same way.\n"
            f"* `{ROOT}/true`: the true (unmagnified) deformed geometry; exact float64 values "
            f"in the component `{EXACT_POSITIONS_COMPONENT}`.\n"
            f"* `{ROOT}/design`: the design geometry (grey).\n"
            f"* Force arrows: {scale_mm_per_kN:g} mm per kN ({self.force_scale_m_per_N / _MM:g} "
            "mm/N); bushing reactions = rotation @ force_local_N as reported by the solver, "
            "drawn at the magnified bushing positions; the applied load at the load point "
            "carried with the magnified wheel.\n"
            "* Channels: `channels/<name>` (unit in the name), inputs under `channels/inputs`, "
            "solver diagnostics under `solver`.\n"
        )

    # ------------------------------------------------------------------ logging

    def _log_static(self) -> None:
        rec = self._rec
        assert rec is not None
        rec.send_recording_name(self.recording_name)
        rec.send_property("virtual_kc", rr.AnyValues(
            exaggerate=self.exaggerate,
            force_scale_mm_per_N=self.force_scale_m_per_N / _MM,
            frame="GRS: X forward, Y left, Z up; metres",
            true_geometry_entity=f"{ROOT}/true",
        ))
        rec.log(ROOT, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("notes", rr.TextDocument(self.notes(), media_type=rr.MediaType.MARKDOWN),
                static=True)
        d = self.design
        if d.links:
            rec.log(f"{ROOT}/design/links", rr.LineStrips3D(
                [[self._design_m[k] for k in keys] for _, keys in d.links],
                radii=0.002, colors=_GREY, labels=[n for n, _ in d.links], show_labels=False,
            ), static=True)
        rec.log(f"{ROOT}/design/hardpoints", rr.Points3D(
            [self._design_m[k] for k in self._keys], radii=0.004, colors=_GREY,
            labels=self._keys, show_labels=False,
        ), static=True)
        rec.log(f"{ROOT}/design/wheel", self._wheel(self._wheel_c0s, self._wheel_q0, _GREY),
                static=True)
        self._init_rows()

    def _wheel(self, centres_m: list, q: tuple, colour: tuple[int, ...]) -> rr.Cylinders3D:
        q = quat_mul(q, _Z_TO_Y)  # scalar-last (x, y, z, w), as rr.Quaternion
        return rr.Cylinders3D(**self._wheel_const(colour), centers=list(centres_m),
                              quaternions=[rr.Quaternion(xyzw=q)] * len(centres_m))

    def _wheel_const(self, colour: tuple[int, ...]) -> dict:
        return dict(lengths=[self.design.wheel_width_mm * _MM],
                    radii=[self.design.wheel_radius_mm * _MM], colors=[colour],
                    fill_mode=rr.components.FillMode.MajorWireframe, labels=["wheel"],
                    show_labels=False)

    def _magnify(self, design_m: np.ndarray, true_m: np.ndarray) -> np.ndarray:
        return design_m + self.exaggerate * (true_m - design_m)

    # ------------------------------------------------------------------ batching

    def _init_rows(self) -> None:
        """The per-step entities, with the components that are the same in every row."""
        P, A = rr.Points3D, rr.Arrows3D
        wheel = {k: v[0] if isinstance(v, list) else v for k, v in self._wheel_const(_WHEEL).items()}
        self._rows = {
            f"{ROOT}/true/hardpoints": _Rows(P, {"radii": 0.003, "colors": _TRUE,
                                                 "show_labels": False},
                                            ("positions", "labels"), exact=True),
            f"{ROOT}/deformed/hardpoints": _Rows(P, {"radii": 0.008, "colors": _POINT,
                                                     "show_labels": False},
                                                 ("positions", "labels")),
            f"{ROOT}/deformed/links": _StripRows({"radii": 0.006, "colors": _LINK,
                                                  "show_labels": False}, self._rigid_idx),
            f"{ROOT}/deformed/spring_rods": _StripRows({"radii": 0.012, "colors": _SPRING,
                                                        "show_labels": True}, self._spring_idx),
            f"{ROOT}/deformed/wheel": _Rows(rr.Cylinders3D, wheel, ("centers", "quaternions")),
            f"{ROOT}/true/wheel_centre": _Rows(P, {"radii": 0.01, "colors": _TRUE,
                                                   "labels": "wheel centre"},
                                               ("positions",), exact=True),
            f"{ROOT}/deformed/bushings": _Rows(P, {"radii": 0.012, "colors": _BUSHING,
                                                   "show_labels": False},
                                               ("positions", "labels")),
            f"{ROOT}/deformed/bushing_forces": _Rows(A, {"radii": 0.004,
                                                         "colors": _BUSHING_FORCE,
                                                         "show_labels": False},
                                                     ("origins", "vectors", "labels")),
            f"{ROOT}/deformed/load": _Rows(A, {"radii": 0.006, "colors": _LOAD,
                                               "show_labels": True},
                                           ("origins", "vectors", "labels")),
            f"{ROOT}/true/load_point": _Rows(P, {"radii": 0.008, "colors": _TRUE,
                                                 "labels": "load point"},
                                             ("positions",), exact=True),
        }

    def _row(self, entity: str, step: int, **values: Any) -> None:
        rows = self._rows[entity]
        rows.steps.append(step)
        for name, value in values.items():
            if name == "exact":
                rows.exact.append(value)  # type: ignore[union-attr]
            else:
                rows.fields[name].append(value)

    def _scalar_rows(self, group: str, name: str) -> _ScalarRows:
        """The buffered rows of one scalar series (created, and its entity named, when new)."""
        key = (group, name)
        entity = self._entity_names.get(key)
        if entity is None:
            entity = self._entity_names[key] = f"{group}/{_esc(name)}" if group != "solver" \
                else f"solver/{name}"
        rows = self._rows.get(entity)
        if rows is None:
            rows = self._rows[entity] = _ScalarRows()
        return rows

    def _scalar_plan(self, channels: tuple, inputs: tuple) -> list:
        """Every scalar series of a step with these channel and input names, in logging order:
        the channels, the inputs, the solver figures and ``converged``."""
        plan = self._scalar_plans.get((channels, inputs))
        if plan is None:
            if len(self._scalar_plans) > 64:
                self._scalar_plans.clear()
            plan = self._scalar_plans[(channels, inputs)] = (
                [self._scalar_rows("channels", str(k)) for k in channels]
                + [self._scalar_rows("channels/inputs", str(k)) for k in inputs]
                + [self._scalar_rows("solver", k) for k in (*_SOLVER_SCALARS, "converged")])
        return plan

    def _send_rows(self) -> None:
        """Send every buffered row: one ``send_columns`` per entity."""
        rec = self._rec
        if rec is None or not self._pending:
            return
        self._pending = 0
        for entity, rows in self._rows.items():
            if not rows.steps:
                continue
            try:
                rec.send_columns(entity, indexes=[rr.TimeColumn(STEP_TIMELINE, sequence=np.asarray(rows.steps,
                                                                                                   dtype=np.int64))],
                                 columns=rows.columns())
            finally:
                rows.clear()

    def write(self, step: Any) -> None:
        """Log one StepRecord (fields as in docs/CONTRACT.md)."""
        if self._rec is None:
            raise RuntimeError("RerunSink is not open")
        N = self.exaggerate
        i = int(step.index)
        rows: list[tuple[str, dict]] = []  # computed first, buffered only when all are known

        # --- hardpoints: true (only those the step reports) and magnified (all design points;
        # a point the step does not report, e.g. on ground, stays at its design position).
        hp = step.hardpoints_mm
        if list(hp) == self._keys:  # the usual case: the step reports every design point
            true_keys = self._keys
            flat = np.concatenate(list(hp.values()), axis=None) if hp else np.zeros(0)
            if flat.shape[0] != 3 * len(hp):  # not one 3-vector each: let reshape(3) say which
                flat = np.array([np.asarray(v, dtype=np.float64).reshape(3) for v in hp.values()])
            pts = flat.astype(np.float64, copy=False).reshape(-1, 3) * _MM
            drawn = self._design_arr + N * (pts - self._design_arr)
        else:
            true_m = {str(k): np.asarray(v, dtype=np.float64).reshape(3) * _MM
                      for k, v in hp.items()}
            true_keys = [k for k in self._keys if k in true_m] + [k for k in true_m
                                                                  if k not in self._design_m]
            pts = np.array([true_m[k] for k in true_keys]).reshape(-1, 3)
            drawn = self._design_arr.copy()
            for k, j in self._index.items():
                if k in true_m:
                    drawn[j] = self._magnify(self._design_arr[j], true_m[k])
        if true_keys:
            rows.append((f"{ROOT}/true/hardpoints",
                         {"positions": pts, "labels": true_keys, "exact": pts}))
        rows.append((f"{ROOT}/deformed/hardpoints", {"positions": drawn, "labels": self._keys}))

        # --- links and spring rods
        if self._rigid:
            rows.append((f"{ROOT}/deformed/links", {
                "strips": drawn,  # cut into the links when the batch is sent (_StripRows)
                "labels": [n for n, _ in self._rigid]}))
        if self._spring_links:
            rod_states = getattr(step, "spring_rods", None) or {}
            labels = []
            for n, _ in self._spring_links:
                state = rod_states.get(n)
                labels.append(n if state is None else f"{n}: {float(state.axial_force_N):.0f} N")
            rows.append((f"{ROOT}/deformed/spring_rods", {
                "strips": drawn, "labels": labels}))

        # --- wheel: magnified centre and magnified rotation (global-frame rotation vector)
        wheel_states = list((getattr(step, "wheels", None) or {}).values())
        poses = ([(w.centre_mm, w.rotation) for w in wheel_states] if len(wheel_states) > 1
                 else [(step.wheel_centre_mm, step.wheel_rotation)])
        centres, quats, trues = [], [], []
        for c0, (centre_mm, rotation) in zip(self._wheel_c0s, poses):
            c_true = np.asarray(centre_mm, dtype=np.float64).reshape(3) * _MM
            q_true = quat_from_matrix(rotation)
            delta = quat_as_rotvec(quat_mul(q_true, self._wheel_q0_inv))
            q_draw = quat_mul(quat_from_rotvec((N * delta[0], N * delta[1], N * delta[2])),
                               self._wheel_q0)
            centres.append(self._magnify(c0, c_true))
            quats.append(quat_mul(q_draw, _Z_TO_Y))
            trues.append(c_true)
            if len(trues) == 1:  # the load point is carried with the first wheel (the loaded one)
                first = (centres[0], q_draw, q_true, c_true)
        rows.append((f"{ROOT}/deformed/wheel", {"centers": centres, "quaternions": quats}))
        c_true_row = np.array(trues).reshape(-1, 3)
        rows.append((f"{ROOT}/true/wheel_centre", {"positions": c_true_row, "exact": c_true_row}))

        # --- bushings: magnified positions and reaction arrows (global = rotation @ local)
        bushings = getattr(step, "bushings", None) or {}
        if bushings:
            names = tuple(bushings)
            cache = self._bushing_cache
            if cache is None or cache[0] != names:
                d_bushings = self.design.bushings
                order = [b for b in d_bushings if b in bushings] + [b for b in bushings
                                                                    if b not in d_bushings]
                p0 = [self._bushing_design_m.get(n, self._design_m.get(n)) for n in order]
                # the design positions as one array (a bushing without one is drawn where it is)
                magnified = np.array([d0 is not None for d0 in p0])[:, None]
                d0s = np.array([np.zeros(3) if d0 is None else d0 for d0 in p0]).reshape(-1, 3)
                cache = self._bushing_cache = (names, order, magnified, d0s)
            _, order, magnified, d0s = cache
            # every bushing at once: positions, and forces in the GRS (rotation @ local force)
            states = [bushings[name] for name in order]
            p_true = np.concatenate([b.position_mm for b in states], axis=None).astype(np.float64, copy=False)
            rot = np.concatenate([b.rotation for b in states], axis=None).astype(np.float64, copy=False)
            f_loc = np.concatenate([b.force_local_N for b in states], axis=None).astype(np.float64, copy=False)
            n_b = len(states)
            p_true = p_true.reshape(n_b, 3) * _MM
            f_global = np.matmul(rot.reshape(n_b, 3, 3), f_loc.reshape(n_b, 3, 1))[:, :, 0]
            pos_a = np.where(magnified, d0s + N * (p_true - d0s), p_true)
            labels = [f"{name}: {f:.0f} N" for name, f in
                      zip(order, np.sqrt(np.einsum("ij,ij->i", f_global, f_global)).tolist())]
            rows.append((f"{ROOT}/deformed/bushings", {"positions": pos_a, "labels": order}))
            rows.append((f"{ROOT}/deformed/bushing_forces", {
                "origins": pos_a, "vectors": f_global * self.force_scale_m_per_N, "labels": labels}))

        # --- applied load: the load point is carried rigidly with the magnified wheel
        p_load = np.asarray(step.load_point_mm, dtype=np.float64).reshape(3) * _MM
        f_load = np.asarray(step.load_force_N, dtype=np.float64).reshape(3)
        c_draw, q_draw, q_true, c_true = first
        p_load_draw = c_draw + quat_matrix(q_draw) @ (quat_matrix(q_true).T @ (p_load - c_true))
        rows.append((f"{ROOT}/deformed/load", {
            "origins": p_load_draw[None, :], "vectors": (f_load * self.force_scale_m_per_N)[None, :],
            "labels": [f"load: {math.sqrt(float(f_load @ f_load)):.0f} N"]}))
        rows.append((f"{ROOT}/true/load_point", {"positions": p_load[None, :],
                                                 "exact": p_load[None, :]}))

        # --- text log
        msg = (f"[{i}] {step.label} (phase {step.phase}): "
               f"{'converged' if step.converged else 'NOT CONVERGED'}, "
               f"{int(step.iterations)} it, residual {float(step.residual_N):.3g} N / "
               f"{float(step.residual_Nmm):.3g} N*mm, {float(step.solve_ms):.1f} ms")
        if step.message:
            msg += f" - {step.message}"
        warnings = tuple(getattr(step, "warnings", ()) or ())
        if warnings:  # validity warnings (virtual_kc.analysis.validity): WARN, as a failed step
            msg += f" - outside the model's validity ({len(warnings)}): " + "; ".join(map(str, warnings))
        level = rr.TextLogLevel.INFO if step.converged and not warnings else rr.TextLogLevel.WARN
        channels, inputs = step.channels, step.inputs
        scalars = [*map(float, channels.values()), *map(float, inputs.values()),
                   *[float(getattr(step, k)) for k in _SOLVER_SCALARS], 1.0 if step.converged else 0.0]

        # --- buffer the rows (nothing above raised: the step is buffered whole)
        for entity, values in rows:
            self._row(entity, i, **values)
        for series, value in zip(self._scalar_plan(tuple(channels), tuple(inputs)), scalars):
            series.steps.append(i)
            series.values.append(value)
        log = self._rows.get("log")
        if log is None:
            log = self._rows["log"] = _Rows(rr.TextLog, {}, ("text", "level"))
        log.steps.append(i)
        log.fields["text"].append((msg,))
        log.fields["level"].append((level,))

        if not self._pending:
            self._pending_since = time.monotonic()
        self._pending += 1
        if (self._pending >= self.batch_steps
                or time.monotonic() - self._pending_since >= self.batch_age_s):
            self._send_rows()


def read_rrd_points(
    path: str | Path,
    entity_path: str,
    *,
    component: str = "Points3D:positions",
) -> dict[int, np.ndarray]:
    """Points logged at ``entity_path`` in a .rrd, per value of the ``"step"`` timeline.

    Returns ``{step: ndarray (N, 3) float64}`` in metres. The default component is Rerun's
    float32 ``Points3D:positions``; pass ``component=EXACT_POSITIONS_COMPONENT`` for the exact
    float64 copy under ``suspension/true/...``. Static rows (no step) are skipped. Reads with
    ``rerun.chunk.RrdReader`` (first recording store in the file). Raises ``KeyError`` if the
    entity/component has no rows on the step timeline.
    """
    from rerun.chunk import RrdReader

    entity = "/" + entity_path.strip("/")
    stream = RrdReader(path).stream().filter(
        content=entity, has_timeline=STEP_TIMELINE, components=component)
    rows: dict[int, np.ndarray] = {}
    for chunk in stream.to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if STEP_TIMELINE not in names or component not in names:
            continue
        steps = batch.column(STEP_TIMELINE).to_pylist()
        values = batch.column(component).to_pylist()
        for s, v in zip(steps, values):
            if v is None:
                continue
            rows[int(s)] = np.array(v, dtype=np.float64).reshape(-1, 3)
    if not rows:
        raise KeyError(f"no {component!r} rows on timeline {STEP_TIMELINE!r} at {entity!r} "
                       f"in {path}")
    return dict(sorted(rows.items()))
