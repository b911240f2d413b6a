"""The one stream of step results that every sink consumes.

A :class:`StepRecord` is what one solved step of a K&C sequence reports, in config units (mm, N,
N*mm, deg) and the vehicle frame of the paper (X forward, Y left, Z up, origin at the front axle
centre). Sinks (CSV, MCAP, ROS topics, Rerun) convert at their own boundary and nowhere else.
"""
from __future__ import annotations

import math
from array import array as _F64_ARRAY
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from ..analysis.validity import step_warnings
from ..solver.result import BushingState, SpringRodState, WheelState

if TYPE_CHECKING:  # the side process that unpickles StepRecords does not import the solver
    from ..analysis.result import SolveResult


@dataclass(frozen=True, eq=False)
class StepRecord:
    index: int  # 0-based step index in the run
    label: str  # human label, e.g. "sweep_up/003"
    phase: str  # phase name from the sequence
    inputs: dict  # swept and held inputs, unit in the key ("Fy_N", "Mz_Nm", "rack_mm", ...)
    channels: dict  # K&C channels, unit in the key (dX_mm ... dToe_deg, dTrack_mm, "<rod>.force_N", ...)
    converged: bool
    iterations: int
    substeps: int
    residual_N: float
    residual_Nmm: float
    solve_ms: float
    message: str
    wheel_centre_mm: np.ndarray  # (3,) deformed wheel centre
    # (3, 3) wheel orientation, columns = heading, spin axis (turned to +Y), up in the GRS: the
    # carrier's axes unless the wheel declares its spin axis (virtual_kc.model.wheel_axes)
    wheel_rotation: np.ndarray
    load_point_mm: np.ndarray  # (3,) current application point of the applied load
    load_force_N: np.ndarray  # (3,)
    load_moment_Nmm: np.ndarray  # (3,) about load_point_mm
    bushings: dict  # name -> BushingState
    spring_rods: dict  # name -> SpringRodState
    hardpoints_mm: dict  # "body/point" -> (3,) deformed position
    chassis_load: np.ndarray  # (6,) N and N*mm about the GRS origin, what goes into the chassis
    equilibrium_error: float  # relative mismatch of chassis reactions and applied loads
    load_fraction: float = 1.0  # 1.0 when converged; how far the load stepping got otherwise
    compliance_6x6: np.ndarray | None = None  # see virtual_kc.analysis.compliance
    dominant_equations: tuple = ()  # (label, residual) of the largest residuals when not converged
    extra: dict = field(default_factory=dict)
    # every wheel by name (model order), WheelState (centre_mm, contact_patch_mm, rotation, side);
    # on an axle compliance_6x6 is then the (6 W, 6 W) matrix of all wheel centres (same units)
    wheels: dict = field(default_factory=dict)
    # validity warnings (virtual_kc.analysis.validity.StepWarning): deflections outside the range where
    # the model's curves mean something; the step still counts as converged
    warnings: tuple = ()

    def __reduce__(self):
        # pickled as a StepPacker message (its layout, one float64 buffer of its arrays, one of
        # its floats, its other values): unpickling ~150 small arrays one by one cost more than
        # the step's solve (docs/performance.md, "Per-step output cost")
        packer = StepPacker()
        return _unpack_message, (packer.message(packer.pack(self)),)

    @property
    def is_axle(self) -> bool:
        return len(self.wheels) > 1

    @property
    def ok(self) -> bool:
        """Converged and finite: safe to publish and record as a valid step."""
        if not self.converged:
            return False
        try:
            return all(map(math.isfinite, self.channels.values()))
        except TypeError:  # a value that is not a number
            return all(np.isfinite(v) for v in self.channels.values())


_FIELDS = None  # the StepRecord field names, in order
_PLAIN, _ARRAY, _ARRAY_DICT, _STATE_DICT = 0, 1, 2, 3
_STATES = (BushingState, SpringRodState, WheelState)
_F64 = np.dtype(np.float64)  # the native float64 dtype: a singleton, compared by identity
_ndarray = np.ndarray


# ------------------------------------------------------------------------------------------------
# a stream of steps (a side process's pipe; one pickled step is a stream of one): the layout
# once, then each step's arrays (one float64 buffer), floats (another) and other values. The
# values come back bit for bit (tests/test_side_process.py); arrays are views into one owned,
# writable copy.
# ------------------------------------------------------------------------------------------------
_FLOAT, _FLOAT_DICT = 4, 5


class StepPacker:
    """Packs the StepRecords of one stream (``virtual_kc.sinks.side_process``) for a
    :class:`StepUnpacker` at the other end: the layout of a step (which field is an array of
    which shape, the keys of its dicts, its element states' classes) goes once, then again only
    when it changes; each step sends its arrays and floats as two buffers and its other values
    (label, message, ints, ...) as they are. The values come back bit for bit and type for type
    (tests/test_side_process.py). A step pickled alone is a stream of one (``__reduce__``).

    ``pack(step)`` returns what to send; ``sent(packed)`` records that the other end has it
    (call it once the send succeeded, so that a failed send does not skip a layout)."""

    def __init__(self) -> None:
        self._layout = None

    def pack(self, rec: "StepRecord") -> tuple:
        global _FIELDS
        if _FIELDS is None:
            _FIELDS = tuple(f.name for f in fields(StepRecord))
        arrays, floats, plains, layout = [], [], [], []
        for name in _FIELDS:
            v = getattr(rec, name)
            t = type(v)
            if t is _ndarray and (v.dtype is _F64 or v.dtype == _F64):
                arrays.append(v)
                layout.append((_ARRAY, v.shape))
            elif t is float:
                floats.append(v)
                layout.append((_FLOAT,))
            elif t is dict and v:
                vals = list(v.values())
                first = type(vals[0])
                types = set(map(type, vals))
                if types == _FLOAT_TYPE:
                    floats += vals
                    layout.append((_FLOAT_DICT, tuple(v)))
                    continue
                if types == _ARRAY_TYPE and {a.dtype for a in vals} == _F64_SET:
                    arrays += vals
                    layout.append((_ARRAY_DICT, tuple(v), tuple([a.shape for a in vals])))
                    continue
                states = _state_columns(vals) if first in _STATES else None
                if states is None:
                    plains.append(v)
                    layout.append((_PLAIN,))
                    continue
                kinds, columns = states
                for kind, col in zip(kinds, columns):
                    if kind[0] == _ARRAY:
                        arrays += col
                    elif kind[0] == _FLOAT:
                        floats += col
                    else:
                        plains.append(tuple(col))
                layout.append((_STATE_DICT, first, tuple(v), kinds))
            else:
                plains.append(v)
                layout.append((_PLAIN,))
        layout = tuple(layout)
        buf = b"".join([a.tobytes() for a in arrays])  # each in C order: a third of a concatenate
        return (None if layout == self._layout else layout, buf, _F64_ARRAY("d", floats).tobytes(),
                tuple(plains), layout)

    def sent(self, packed: tuple) -> None:
        self._layout = packed[4]

    @staticmethod
    def message(packed: tuple) -> tuple:
        """What crosses the pipe: the layout only when new."""
        return packed[:4]


def _state_columns(vals):
    """The element states ``vals`` (one class) field by field: (kinds, columns), a kind per field
    (``(_ARRAY, shape)``, ``(_FLOAT,)`` or ``(_PLAIN,)``, the same in every state), a column the
    field's values in state order; None if the states differ in kind or shape."""
    cls = type(vals[0])
    rows = []
    for st in vals:
        if type(st) is not cls:
            return None
        rows.append(list(st.__dict__.values()))
    columns = list(zip(*rows))
    kinds = []
    for col in columns:
        types = set(map(type, col))
        if types == _ARRAY_TYPE:
            shapes = {x.shape for x in col}
            if len(shapes) != 1 or {x.dtype for x in col} != _F64_SET or not col[0].shape:
                return None  # arrays of several shapes or another dtype: the states go whole
            kinds.append((_ARRAY, col[0].shape))
        elif types == _FLOAT_TYPE:
            kinds.append((_FLOAT,))
        else:
            kinds.append((_PLAIN,))
    return tuple(kinds), columns


_ARRAY_TYPE, _FLOAT_TYPE, _F64_SET = {_ndarray}, {float}, {_F64}


class StepUnpacker:
    """The other end of a :class:`StepPacker`: ``unpack(message)`` is the StepRecord."""

    def __init__(self) -> None:
        self._layout = None

    def unpack(self, message: tuple) -> "StepRecord":
        layout, buf, float_bytes, plains = message
        if layout is not None:
            self._layout = layout
        elif self._layout is None:
            raise ValueError("a step without its layout: the stream lost a message")
        flat = np.frombuffer(buf, dtype=np.float64).copy()  # owned and writable, as the originals
        fl = _F64_ARRAY("d", float_bytes).tolist()
        pos = fpos = ppos = 0
        values = []
        for item in self._layout:
            tag = item[0]
            if tag == _ARRAY:
                n = math.prod(item[1])
                values.append(flat[pos:pos + n].reshape(item[1]))
                pos += n
            elif tag == _FLOAT:
                values.append(fl[fpos])
                fpos += 1
            elif tag == _PLAIN:
                values.append(plains[ppos])
                ppos += 1
            elif tag == _FLOAT_DICT:
                keys = item[1]
                values.append(dict(zip(keys, fl[fpos:fpos + len(keys)])))
                fpos += len(keys)
            elif tag == _ARRAY_DICT:
                keys, shapes = item[1], item[2]
                n = len(keys)
                if n and all(sh == (3,) for sh in shapes):  # hardpoints: rows of one block
                    values.append(dict(zip(keys, flat[pos:pos + 3 * n].reshape(n, 3))))
                    pos += 3 * n
                else:
                    d = {}
                    for k, sh in zip(keys, shapes):
                        m = math.prod(sh)
                        d[k] = flat[pos:pos + m].reshape(sh)
                        pos += m
                    values.append(d)
            else:  # _STATE_DICT, field by field
                cls, keys, kinds = item[1], item[2], item[3]
                n = len(keys)
                columns = []
                for kind in kinds:
                    if kind[0] == _ARRAY:
                        m = math.prod(kind[1])
                        columns.append(flat[pos:pos + m * n].reshape((n,) + kind[1]))
                        pos += m * n
                    elif kind[0] == _FLOAT:
                        columns.append(fl[fpos:fpos + n])
                        fpos += n
                    else:
                        columns.append(plains[ppos])
                        ppos += 1
                values.append({k: cls(*args) for k, args in zip(keys, zip(*columns))})
        return StepRecord(*values)


def _unpack_message(message: tuple) -> "StepRecord":
    """A step pickled alone (``StepRecord.__reduce__``): a stream of one message."""
    return StepUnpacker().unpack(message)


EQUILIBRIUM_TOLERANCE = 1e-6  # relative; a step beyond it is flagged as failed, never published


def step_record(index: int, label: str, phase: str, inputs: dict, result: SolveResult,
                compliance=None, extra: dict | None = None) -> StepRecord:
    """Build a :class:`StepRecord` from a solve result.

    Every step passes the global equilibrium check here: the chassis reactions must balance the
    applied loads to :data:`EQUILIBRIUM_TOLERANCE` relative, or to the solver's own tolerance when
    little or nothing is applied (:meth:`~virtual_kc.solver.result.Equilibrium.balanced`). A
    converged solve that fails it (which would
    mean an error in the equations, not a hard load) is reported as not converged.

    ``warnings`` are :func:`virtual_kc.analysis.validity.step_warnings` of the state the step reports
    (of every step, converged or not: a failed step reports its last converged load step).
    ``extra``: the record's ``extra`` (a copy).
    """
    p, F, M = result.load_resultant
    eq = result.equilibrium_error()
    converged = bool(result.converged)
    message = result.message
    if converged and not result.balanced(EQUILIBRIUM_TOLERANCE):
        converged = False
        message = f"failed the global equilibrium check: relative error {eq:.3g} > {EQUILIBRIUM_TOLERANCE:g}"
    return StepRecord(
        index=index, label=label, phase=phase, inputs=dict(inputs), channels=dict(result.channels),
        converged=converged, iterations=int(result.iterations), substeps=int(result.substeps),
        residual_N=float(result.residual_N), residual_Nmm=float(result.residual_Nmm),
        solve_ms=float(result.solve_ms), message=message,
        wheel_centre_mm=result.wheel_centre_mm, wheel_rotation=result.wheel_rotation,
        load_point_mm=np.asarray(p), load_force_N=np.asarray(F), load_moment_Nmm=np.asarray(M),
        bushings=result.bushings, spring_rods=result.spring_rods, hardpoints_mm=result.hardpoints_mm,
        chassis_load=result.chassis_load, equilibrium_error=eq,
        load_fraction=float(result.load_fraction), compliance_6x6=compliance,
        dominant_equations=tuple(result.dominant_equations()) if not result.converged else (),
        wheels=dict(result.wheel_states),
        warnings=step_warnings(result.model, result), extra={} if extra is None else dict(extra))


__all__ = ["StepRecord", "step_record", "StepPacker", "StepUnpacker", "BushingState", "SpringRodState", "WheelState"]
