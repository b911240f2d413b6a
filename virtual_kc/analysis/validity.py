"""Validity warnings: a converged step that leaves the range where the model means something.

A solve converges for whatever the model's curves say, also at deflections where they are
extrapolations (beyond a measured table) or plainly unphysical (a bushing deflected by 300 mm).
The numbers are then right for the model and wrong for the suspension. :func:`step_warnings`
checks one solved state and returns a :class:`StepWarning` for each deflection outside a range:

``table_range``
    a bushing direction's (or a spring rod's axial) deflection beyond the first or last point of
    its ``table`` curve (with a clearance, the table's ends moved out by the clearance, as the
    curve is);
``valid_range``
    a deflection outside the curve's optional ``valid_range: [lo, hi]`` (the element's own
    deflection: the bushing's mm or deg in that direction, or the rod's ``ua`` in mm);
``deflection_limit``
    by default (:class:`ValidityLimits`), a bushing direction whose curve states no range of its
    own (no table, no ``valid_range``) deflected more than 25 mm (x, y, z) or 30 deg (rx, ry, rz);
``stop_travel``
    a spring rod beyond its bump or rebound stop's physical travel: the stop's ``travel_mm``
    beyond its ``clearance_mm`` when given, else the end of the stop's ``table`` curve (see
    :func:`virtual_kc.model.curves.stop_curve`).

Deflections are those the solver evaluates the curves at: ``BushingState.deformation_local``
(side B relative to side A in the bushing frame: x, y, z mm; X1Z2Y3 angles rx, ry, rz deg) and
``SpringRodState.axial_deformation_mm`` (positive in compression). A limit is passed when the
deflection is strictly beyond it. The warnings change nothing in the solution or the exit code;
they travel with the step (``StepRecord.warnings``) to every output.

Text of one warning (``str(w)``), as it appears in ``results.csv``'s ``warnings`` column (joined
by ``"; "``) and on the ROS ``status`` topic: ``<kind>: <element> <direction> <what>``, e.g.
``deflection_limit: bushing LAFc z deflection -31.2 mm beyond the default limit of +-25 mm``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.elements import DIRECTIONS

KINDS = ("table_range", "valid_range", "deflection_limit", "stop_travel")
SEPARATOR = "; "  # between the warnings of one step in a CSV cell


@dataclass(frozen=True)
class ValidityLimits:
    """The default bushing limits, for directions whose curve gives no range of its own."""

    translation_mm: float = 25.0  # |x|, |y|, |z| deflection of a bushing
    rotation_deg: float = 30.0  # |rx|, |ry|, |rz| (X1Z2Y3 angles of the relative rotation)


DEFAULT_LIMITS = ValidityLimits()


@dataclass(frozen=True)
class StepWarning:
    """One deflection outside its range. ``value`` and ``limit`` in ``unit`` (mm or deg)."""

    kind: str  # one of KINDS
    element: str  # bushing or spring rod name
    direction: str  # x, y, z, rx, ry, rz for a bushing; "axial" for a spring rod
    value: float  # the deflection
    limit: float  # the end of the range it passed
    unit: str  # "mm" or "deg"
    text: str  # the one-line reason

    def __str__(self) -> str:
        return self.text


def _num(v: float) -> str:
    return f"{v:.4g}"


def _range_text(lo: float, hi: float, unit: str) -> str:
    if math.isinf(lo):
        return f"up to {_num(hi)} {unit}"
    if math.isinf(hi):
        return f"down to {_num(lo)} {unit}"
    return f"{_num(lo)} to {_num(hi)} {unit}"


def _check(out, element, label, direction, u, unit, limits):
    for lim in limits:
        if lim.lo <= u <= lim.hi or math.isnan(u):
            continue
        bound = lim.hi if u > lim.hi else lim.lo
        of = f"its {lim.part}'s" if lim.part else "its"
        if lim.kind == "table_range":
            why = f"beyond {of} table ({_range_text(lim.lo, lim.hi, unit)}): extrapolated"
        elif lim.kind == "valid_range":
            why = f"outside {of} valid_range ({_range_text(lim.lo, lim.hi, unit)})"
        else:  # stop_travel
            why = f"beyond {of} physical travel ({_range_text(lim.lo, lim.hi, unit)})"
        what = "axial deformation" if direction == "axial" else f"{direction} deflection"
        out.append(StepWarning(lim.kind, element, direction, float(u), float(bound), unit,
                               f"{lim.kind}: {label} {what} {_num(u)} {unit} {why}"))


_BOXES: dict = {}  # (id(model), limits) -> (weak reference to the model, lo, hi): see _in_range_box


def _in_range_box(model, limits: ValidityLimits):
    """``(lo, hi)``, each ``(n_bushings, 6)``: the deflections of every bushing direction that no
    range of :func:`step_warnings` excludes (the intersection of its curve's limits, or the
    default limit when the curve gives none). Made once per model."""
    import weakref

    key = (id(model), limits)
    hit = _BOXES.get(key)
    if hit is not None and hit[0]() is model:
        return hit[1], hit[2]
    n = len(model.bushings)
    lo, hi = np.full((n, 6), -math.inf), np.full((n, 6), math.inf)
    for k, b in enumerate(model.bushings):
        for j, curve in enumerate(b.curves):
            if curve.limits:
                lo[k, j] = max(lim.lo for lim in curve.limits)
                hi[k, j] = min(lim.hi for lim in curve.limits)
            else:
                lim = limits.translation_mm if j < 3 else limits.rotation_deg
                lo[k, j], hi[k, j] = -lim, lim
    if len(_BOXES) > 64:
        _BOXES.clear()
    _BOXES[key] = (weakref.ref(model), lo, hi)
    return lo, hi


def step_warnings(model, result, limits: ValidityLimits = DEFAULT_LIMITS) -> tuple:
    """The :class:`StepWarning` s of one solved state (a :class:`~virtual_kc.solver.SolveResult`,
    or anything with its ``bushings`` and ``spring_rods`` dicts), in model order: bushings
    (directions x .. rz), then spring rods. Empty when everything is in range."""
    out = []
    states = result.bushings
    bushings = model.bushings
    todo = None  # (bushing, direction index) pairs to check, in model order; None: all of them
    if len(states) == len(bushings) and bushings:
        # one comparison of arrays against the box no range excludes: only a deflection outside
        # it (or a NaN) can give a warning, and only those are checked one by one below, in the
        # same order (bushings in model order, directions x .. rz)
        try:
            q = np.array([states[b.name].deformation_local for b in bushings], dtype=float)
        except KeyError:
            q = None
        if q is not None and q.shape == (len(bushings), 6):
            lo, hi = _in_range_box(model, limits)
            inside = (lo <= q) & (q <= hi)
            if inside.all():
                todo = []
            else:
                rows, cols = np.nonzero(~inside)
                todo = [(bushings[i], j) for i, j in zip(rows.tolist(), cols.tolist())]
    if todo is None:
        todo = [(b, k) for b in bushings if b.name in states for k in range(len(b.curves))]
    for b, k in todo:
        u = float(states[b.name].deformation_local[k])
        d, curve = DIRECTIONS[k], b.curves[k]
        unit = "mm" if k < 3 else "deg"
        if curve.limits:
            _check(out, b.name, f"bushing {b.name}", d, u, unit, curve.limits)
        else:
            lim = limits.translation_mm if k < 3 else limits.rotation_deg
            if abs(u) > lim:
                out.append(StepWarning("deflection_limit", b.name, d, u, math.copysign(lim, u), unit,
                                       f"deflection_limit: bushing {b.name} {d} deflection {_num(u)} {unit} "
                                       f"beyond the default limit of +-{_num(lim)} {unit}"))
    rods = result.spring_rods
    for r in model.spring_rods:
        st = rods.get(r.name)
        if st is not None and r.axial.limits:
            _check(out, r.name, f"spring rod {r.name}", "axial", float(st.axial_deformation_mm), "mm",
                   r.axial.limits)
    return tuple(out)


def warnings_text(warnings) -> str:
    """The ``warnings`` cell of ``results.csv``: the texts joined by ``"; "`` ("" for none)."""
    return SEPARATOR.join(str(w) for w in warnings)


def kinds_of_text(text: str) -> list:
    """The kinds of the warnings in a ``warnings`` cell (the inverse of :func:`warnings_text`)."""
    return [part.split(":", 1)[0] for part in text.split(SEPARATOR)] if text else []


def warnings_from_text(text: str) -> tuple:
    """:class:`StepWarning` s rebuilt from a ``warnings`` cell (a recording's row, say): kind and
    text only; element, direction and unit are empty and the numbers NaN."""
    return tuple(StepWarning(part.split(":", 1)[0], "", "", math.nan, math.nan, "", part)
                 for part in text.split(SEPARATOR)) if text else ()


def summary_line(summary) -> str:
    """One line on the run's validity warnings (``summary["warnings"]``), "" when there are none."""
    w = (summary or {}).get("warnings") or {}
    n = w.get("steps") or 0
    if not n:
        return ""
    solved = (summary.get("steps") or {}).get("solved")
    kinds = ", ".join(f"{k} {v}" for k, v in sorted((w.get("by_kind") or {}).items()))
    line = (f"WARNING: {n} of {solved} steps outside the model's validity ({kinds}); "
            "see the warnings column of results.csv")
    first = (w.get("first_steps") or [None])[0]
    if first:
        texts = first["warnings"].split(SEPARATOR)
        more = f" (+{len(texts) - 1} more)" if len(texts) > 1 else ""
        line += f"; first: step {first['step']} {first['label']}: {texts[0]}{more}"
    return line


STATUS_MARK = "; outside the model's validity ("  # what ROS status messages append (ros_messages)


__all__ = ["step_warnings", "StepWarning", "ValidityLimits", "DEFAULT_LIMITS", "KINDS", "warnings_text",
           "kinds_of_text", "warnings_from_text", "summary_line", "STATUS_MARK", "SEPARATOR"]
