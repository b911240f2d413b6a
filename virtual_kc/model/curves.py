"""Force-deflection characteristics of bushings and spring rods.

Every characteristic the config can describe (linear, polynomial, the paper's Eq. 90 form, a table
of measured points, any of these with a clearance, and sums of them such as a spring plus a bump
stop) is compiled at load time into one form: a **piecewise polynomial**. Knots split the
deflection axis into segments; segment ``j`` evaluates ``sum_i c[j, i] * (u - origin[j])**i``.

That single form lets the solver evaluate every curve of the model in one vectorised call
(:class:`CurveBank`), for real or complex deflections (the complex step gives the exact tangent
stiffness). Units are the config's: translations in mm giving N, rotations in deg giving N*mm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .yamlio import Field

DEGREE = 5  # highest polynomial degree stored per segment (Eq. 90 is fifth degree)

# Shorthand stiffnesses, documented in the README.
RIGID_TRANSLATION_N_per_mm = 1.0e5
RIGID_ROTATION_Nmm_per_deg = 1.0e7
BALL_JOINT_ROTATION_Nmm_per_deg = 100.0  # 0.1 N*m/deg, the order of a ball joint's friction torque; it also fixes link spin

# Absurd-stiffness guard for config validation.
MAX_RATE = 1.0e12


@dataclass(frozen=True)
class Segment:
    origin: float
    coeffs: tuple  # c0..c5


@dataclass(frozen=True)
class CurveLimit:
    """A deflection range in which a curve means something (checked by :mod:`virtual_kc.analysis.validity`).

    ``lo``/``hi`` are on the deflection axis the curve is evaluated on (the bushing's deflection in
    mm or deg, a spring rod's ``ua`` in mm); -inf/+inf where that side is open. ``kind``:
    ``table_range`` (the first and last point of a ``table``, moved out by a clearance with the
    curve), ``valid_range`` (the curve's optional ``valid_range``, as written) or ``stop_travel`` (a
    bump or rebound stop's physical travel). ``part``: "" for the curve itself, ``bump stop`` or
    ``rebound stop`` for the stop it came from.
    """

    kind: str
    lo: float
    hi: float
    part: str = ""


@dataclass(frozen=True)
class Curve:
    """A piecewise-polynomial characteristic F(u), ``len(segments) == len(knots) + 1``.

    ``limits``: the :class:`CurveLimit` ranges of validity the config gave it (none for a plain
    polynomial without ``valid_range``); they do not change the force.
    """

    knots: tuple = ()
    segments: tuple = (Segment(0.0, (0.0,) * (DEGREE + 1)),)
    description: str = ""
    limits: tuple = ()

    def __call__(self, u):
        """Evaluate for a scalar or array ``u`` (real)."""
        u = np.asarray(u, dtype=float)
        seg = np.searchsorted(np.asarray(self.knots, dtype=float), u, side="right") if self.knots else np.zeros(
            u.shape, dtype=int)
        out = np.zeros(u.shape)
        for j, s in enumerate(self.segments):
            m = seg == j
            if np.any(m):
                x = u[m] - s.origin
                out[m] = np.polyval(list(reversed(s.coeffs)), x)
        return out if out.ndim else float(out)

    def slope_at_zero(self) -> float:
        h = 1e-6
        return float((self(h) - self(-h)) / (2 * h))

    def scaled(self, factor: float, part: str = "all") -> "Curve":
        """Scale the whole curve, or only its nonlinear (degree >= 2) polynomial terms."""
        segs = []
        for s in self.segments:
            c = list(s.coeffs)
            if part == "all":
                c = [factor * v for v in c]
            elif part == "nonlinear":
                c = c[:2] + [factor * v for v in c[2:]]
            else:
                raise ValueError(part)
            segs.append(Segment(s.origin, tuple(c)))
        return Curve(self.knots, tuple(segs), self.description + f" x{factor:g}({part})", self.limits)


def _zero_coeffs():
    return (0.0,) * (DEGREE + 1)


def polynomial_curve(coeffs_from_degree1, description="") -> Curve:
    c = [0.0] + [float(v) for v in coeffs_from_degree1]
    c = (c + [0.0] * (DEGREE + 1))[: DEGREE + 1]
    return Curve((), (Segment(0.0, tuple(c)),), description)


def linear_curve(rate: float) -> Curve:
    return polynomial_curve([rate], f"linear {rate:g}")


def with_clearance(curve: Curve, clearance: float) -> Curve:
    """Dead band: F = 0 for |u| < clearance; beyond it the curve acts on (u -/+ clearance)."""
    if clearance == 0:
        return curve
    neg = _shift(curve, -clearance, side="negative")
    pos = _shift(curve, +clearance, side="positive")
    knots = tuple(neg[0]) + (-clearance, clearance) + tuple(pos[0])
    segs = tuple(neg[1]) + (Segment(0.0, _zero_coeffs()),) + tuple(pos[1])
    limits = tuple(replace(lim, lo=lim.lo - clearance, hi=lim.hi + clearance) if lim.kind == "table_range" else lim
                   for lim in curve.limits)
    return Curve(knots, segs, curve.description + f" clearance {clearance:g}", limits)


def _shift(curve: Curve, offset: float, side: str):
    """The part of ``curve`` on one side of zero, moved by ``offset`` along u."""
    knots = list(curve.knots)
    segs = list(curve.segments)
    # Split at 0 so that each side is a clean set of segments.
    if 0.0 not in knots:
        j = int(np.searchsorted(knots, 0.0, side="right"))
        knots.insert(j, 0.0)
        segs.insert(j, segs[j])
    j0 = knots.index(0.0)
    if side == "negative":
        k = [x + offset for x in knots[:j0]]
        s = [Segment(sg.origin + offset, sg.coeffs) for sg in segs[: j0 + 1]]
    else:
        k = [x + offset for x in knots[j0 + 1:]]
        s = [Segment(sg.origin + offset, sg.coeffs) for sg in segs[j0 + 1:]]
    return k, s


def stop_curve(curve: Curve, clearance: float, kind: str, travel_mm: float | None = None) -> Curve:
    """A one-sided stop: engages beyond +clearance (bump) or below -clearance (rebound).

    With ``x >= 0`` the stop's compression beyond its clearance, a bump stop adds ``g(x)`` at
    ``ua = clearance + x``, a rebound stop adds ``g(-x)`` at ``ua = -(clearance + x)``: the rebound
    stop uses the **negative branch** of its curve ``g`` as written (a table's points at negative
    deflections, a polynomial's odd and even terms as they are), not the mirror image ``-g(x)``.
    A rebound curve that is odd (``-g(x) == g(-x)``) gives the same either way.

    Limits (:class:`CurveLimit`): the stop's physical travel is ``travel_mm`` beyond the clearance
    when given, else the end of its curve's ``table`` on the stop's side (kind ``stop_travel``;
    with ``travel_mm`` the table's end stays a ``table_range`` limit). A ``valid_range`` of the
    stop's curve is on the rod's ``ua`` axis, as written; only its side of the stop is kept.
    """
    zero = Segment(0.0, _zero_coeffs())
    bump = kind == "bump"
    part = "bump stop" if bump else "rebound stop"
    inf = float("inf")
    limits = []
    for lim in curve.limits:
        if lim.kind == "table_range":
            end = lim.hi + clearance if bump else lim.lo - clearance
            k = "table_range" if travel_mm is not None else "stop_travel"
        else:
            end = lim.hi if bump else lim.lo
            k = lim.kind
        if math.isfinite(end):
            limits.append(CurveLimit(k, -inf if bump else end, end if bump else inf, part))
    if travel_mm is not None:
        end = clearance + travel_mm
        limits.append(CurveLimit("stop_travel", -inf if bump else -end, end if bump else inf, part))
    if bump:
        k, s = _shift(curve, clearance, "positive")
        return Curve(tuple([clearance] + k), tuple([zero] + s), f"bump stop at {clearance:g}", tuple(limits))
    k, s = _shift(curve, -clearance, "negative")
    return Curve(tuple(k + [-clearance]), tuple(s + [zero]), f"rebound stop at {-clearance:g}", tuple(limits))


def add_curves(a: Curve, b: Curve) -> Curve:
    """Sum of two piecewise polynomials (knots merged, coefficients re-expanded about origin 0)."""
    knots = sorted(set(a.knots) | set(b.knots))
    edges = [-np.inf] + knots + [np.inf]
    segs = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        mid = _interior(lo, hi)
        ca = _about_zero(_segment_at(a, mid))
        cb = _about_zero(_segment_at(b, mid))
        segs.append(Segment(0.0, tuple(x + y for x, y in zip(ca, cb))))
    return Curve(tuple(knots), tuple(segs), f"{a.description} + {b.description}", a.limits + b.limits)


def _interior(lo, hi):
    if np.isinf(lo) and np.isinf(hi):
        return 0.0
    if np.isinf(lo):
        return hi - 1.0
    if np.isinf(hi):
        return lo + 1.0
    return 0.5 * (lo + hi)


def _segment_at(c: Curve, u) -> Segment:
    j = int(np.searchsorted(np.asarray(c.knots, float), u, side="right")) if c.knots else 0
    return c.segments[j]


def _about_zero(seg: Segment):
    """Coefficients of sum c_i (u - o)^i re-expanded in powers of u."""
    from math import comb
    o = seg.origin
    out = [0.0] * (DEGREE + 1)
    for i, ci in enumerate(seg.coeffs):
        if ci == 0.0:
            continue
        for k in range(i + 1):
            out[k] += ci * comb(i, k) * (-o) ** (i - k)
    return tuple(out)


def table_curve(points, interpolation="linear", description="table") -> Curve:
    """Measured points (u, F), strictly increasing u. Outside the table the end slope continues.

    ``linear``: straight segments; outside, the end segments' lines continue.
    ``smooth``: a monotone C1 cubic Hermite through the points. Slopes ``d_k`` at the points:
    interior points as PCHIP (scipy's ``PchipInterpolator``): 0 where the secants ``delta`` on
    either side differ in sign or one is 0, else the weighted harmonic mean
    ``(w1 + w2) / (w1 / delta[k-1] + w2 / delta[k])``, ``w1 = 2 h[k] + h[k-1]``,
    ``w2 = h[k] + 2 h[k-1]``; the two END points take their end segment's secant,
    ``d_0 = delta[0]`` and ``d_n = delta[-1]`` (not scipy's three-point end rule), and outside
    the table the curve is the straight line at that slope. Between the two points nearest each
    end the curve therefore differs from scipy's; elsewhere it is the same.
    The table's first and last deflection are its ``table_range`` :class:`CurveLimit`.
    """
    u = np.array([p[0] for p in points], float)
    f = np.array([p[1] for p in points], float)
    n = len(u)
    h = np.diff(u)
    delta = np.diff(f) / h
    segs = []
    if interpolation == "linear":
        for j in range(n - 1):
            segs.append(Segment(u[j], (f[j], delta[j], 0, 0, 0, 0)))
        first = Segment(u[0], (f[0], delta[0], 0, 0, 0, 0))
        last = Segment(u[-1], (f[-1], delta[-1], 0, 0, 0, 0))
    else:  # monotone cubic Hermite (PCHIP slopes inside, end secants at the ends), C1, no overshoot
        d = np.zeros(n)
        for j in range(1, n - 1):
            if delta[j - 1] * delta[j] > 0:
                w1 = 2 * h[j] + h[j - 1]
                w2 = h[j] + 2 * h[j - 1]
                d[j] = (w1 + w2) / (w1 / delta[j - 1] + w2 / delta[j])
        d[0], d[-1] = delta[0], delta[-1]
        for j in range(n - 1):
            c2 = (3 * delta[j] - 2 * d[j] - d[j + 1]) / h[j]
            c3 = (d[j] + d[j + 1] - 2 * delta[j]) / h[j] ** 2
            segs.append(Segment(u[j], (f[j], d[j], c2, c3, 0, 0)))
        first = Segment(u[0], (f[0], d[0], 0, 0, 0, 0))
        last = Segment(u[-1], (f[-1], d[-1], 0, 0, 0, 0))
    return Curve(tuple(u), tuple([first] + segs + [last]), description,
                 (CurveLimit("table_range", float(u[0]), float(u[-1])),))


# ----------------------------------------------------------------------------------------------
# Parsing from config
# ----------------------------------------------------------------------------------------------
CURVE_TYPES = ("linear", "polynomial", "magri", "table")
#: Points of one table curve at most (a measured characteristic has tens to hundreds).
MAX_TABLE_POINTS = 10_000


def parse_curve(fld: Field, unit: str) -> Curve:
    """Parse one characteristic. ``unit`` names the rate unit, e.g. 'N/mm' or 'N*mm/deg'."""
    v = fld.value
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        rate = fld.number(f"a stiffness rate in {unit} (>= 0)", nonnegative=True, max_abs=MAX_RATE)
        return linear_curve(rate)
    fld.mapping(f"a stiffness rate in {unit}, or a mapping with 'type' ({', '.join(CURVE_TYPES)})")
    kind = fld.get("type", expected=f"one of {', '.join(CURVE_TYPES)}").text(choices=CURVE_TYPES)
    common = ("type", "clearance", "scale", "valid_range")
    if kind == "linear":
        fld.check_keys(common + ("rate",), ("rate",))
        curve = linear_curve(fld.get("rate").number(f"a stiffness rate in {unit} (>= 0)", nonnegative=True,
                                                     max_abs=MAX_RATE))
    elif kind == "polynomial":
        fld.check_keys(common + ("coefficients",), ("coefficients",))
        items = fld.get("coefficients").list(
            f"a list of 1 to {DEGREE} coefficients c1..c{DEGREE} of F = c1*u + c2*u^2 + ...", min_len=1)
        if len(items) > DEGREE:
            raise fld.get("coefficients").error(f"a list of {len(items)} items",
                                                f"at most {DEGREE} coefficients (degree {DEGREE})")
        coeffs = [it.number("a finite coefficient", max_abs=MAX_RATE) for it in items]
        if coeffs[0] < 0:
            raise items[0].error(f"the number {coeffs[0]!r}", f"a non-negative linear rate c1 in {unit}")
        curve = polynomial_curve(coeffs, "polynomial")
    elif kind == "magri":
        fld.check_keys(common + ("rate", "c5"), ("rate",))
        rate = fld.get("rate").number(f"a linear rate in {unit} (>= 0)", nonnegative=True, max_abs=MAX_RATE)
        c5 = fld.get("c5", 1.0).number("a non-negative fifth-degree coefficient", nonnegative=True,
                                       max_abs=MAX_RATE)
        curve = polynomial_curve([rate, 0, 0, 0, c5], f"magri rate {rate:g} c5 {c5:g}")
    else:
        fld.check_keys(common + ("points", "interpolation"), ("points",))
        interp = fld.get("interpolation", "linear").text(choices=("linear", "smooth"))
        pts_f = fld.get("points")
        n_min = 2 if interp == "linear" else 3
        pts = pts_f.list(f"a list of at least {n_min} [deflection, force] pairs ({interp} interpolation)",
                         min_len=n_min)
        if len(pts) > MAX_TABLE_POINTS:  # refused before the curve is built (a 5 MB table: ~8 s)
            raise pts_f.error(f"a table of {len(pts)} points", f"at most {MAX_TABLE_POINTS} points")
        points = [p.vector(2, "a [deflection, force] pair of finite numbers") for p in pts]
        for a, b, pf in zip(points[:-1], points[1:], pts[1:]):
            if not b[0] > a[0]:
                raise pf.error(f"deflection {b[0]!r} after {a[0]!r}", "strictly increasing deflections")
            if b[1] < a[1]:
                raise pf.error(f"force {b[1]!r} after {a[1]!r} (a negative stiffness)",
                               "non-decreasing forces (a characteristic must not soften below zero rate)")
            rate = (b[1] - a[1]) / (b[0] - a[0])
            if not rate <= MAX_RATE:  # also catches an overflow to inf
                raise pf.error(f"a rate of {rate:g} {unit} from the previous point",
                               f"at most {MAX_RATE:g} {unit} between table points")
        if not points[0][0] <= 0.0 <= points[-1][0]:
            raise pts_f.error(f"deflections from {points[0][0]!r} to {points[-1][0]!r}",
                              "a table that spans zero deflection")
        with np.errstate(over="ignore", invalid="ignore"):
            curve = table_curve(points, interp)
        if not all(np.isfinite(c) for sg in curve.segments for c in sg.coeffs):
            raise pts_f.error("a table whose interpolation overflows (points too close or too large)",
                              f"deflections and forces of plausible size (rates up to {MAX_RATE:g} {unit})")
        f0 = curve(0.0)
        fmax = max(abs(p[1]) for p in points)
        if abs(f0) > 1e-6 * max(fmax, 1.0):
            raise pts_f.error(f"a force of {f0:g} at zero deflection",
                              "zero force at zero deflection (an unloaded bushing carries nothing)")
    if fld.has("scale"):
        curve = curve.scaled(fld.get("scale").number("a positive scale factor", positive=True, max_abs=1e6))
    if fld.has("clearance"):
        curve = with_clearance(curve, fld.get("clearance").number(
            "a non-negative clearance (mm or deg)", nonnegative=True, max_abs=1e3))
    if fld.has("valid_range"):
        curve = replace(curve, limits=curve.limits + (parse_valid_range(fld.get("valid_range"), unit),))
    return curve


def parse_valid_range(fld: Field, unit: str) -> CurveLimit:
    """``valid_range: [lo, hi]``: the deflection range (mm or deg, the element's own deflection,
    clearance included) in which the curve is trusted; ``lo <= 0 <= hi``, ``lo < hi``."""
    what = "mm" if unit.startswith("N/") else "deg"
    expected = f"[lowest, highest] deflection in {what}, two finite numbers with lowest <= 0 <= highest"
    lo, hi = fld.vector(2, expected, max_abs=1e4)
    if not (lo <= 0.0 <= hi and lo < hi):
        raise fld.error(f"the range [{lo!r}, {hi!r}]", expected + " (the design position, zero deflection, "
                        "must be inside)")
    return CurveLimit("valid_range", float(lo), float(hi))


# ----------------------------------------------------------------------------------------------
# Vectorised evaluation
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CurveBank:
    """Many curves packed into arrays, evaluated together.

    ``evaluate(u)`` takes deflections of shape (..., C) (real or complex) and returns forces of the
    same shape. Complex inputs take the segment chosen by the real part, so the complex-step
    derivative is the exact slope of the active segment.
    """

    curves: tuple
    knots: np.ndarray = field(init=False)  # (C, K) padded with +inf
    origins: np.ndarray = field(init=False)  # (C, K+1)
    coeffs: np.ndarray = field(init=False)  # (C, K+1, D+1)
    simple: bool = field(init=False)

    def __post_init__(self):
        C = len(self.curves)
        K = max((len(c.knots) for c in self.curves), default=0)
        knots = np.full((C, K), np.inf)
        origins = np.zeros((C, K + 1))
        coeffs = np.zeros((C, K + 1, DEGREE + 1))
        for i, c in enumerate(self.curves):
            knots[i, : len(c.knots)] = c.knots
            for j, s in enumerate(c.segments):
                origins[i, j] = s.origin
                coeffs[i, j, :] = s.coeffs
        for name, val in (("knots", knots), ("origins", origins), ("coeffs", coeffs)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "simple", K == 0)

    def __len__(self):
        return len(self.curves)

    def evaluate(self, u):
        if self.simple:
            c = self.coeffs[:, 0, :]  # (C, D+1)
            x = u - self.origins[:, 0]
            out = c[:, DEGREE] * x
            for i in range(DEGREE - 1, 0, -1):
                out = (out + c[:, i]) * x
            return out + c[:, 0]
        ur = u.real if np.iscomplexobj(u) else u
        seg = (ur[..., None] >= self.knots).sum(axis=-1)  # (..., C)
        C = len(self.curves)
        idx = np.arange(C)
        o = self.origins[idx, seg]
        c = self.coeffs[idx, seg]  # (..., C, D+1)
        x = u - o
        out = c[..., DEGREE] * x
        for i in range(DEGREE - 1, 0, -1):
            out = (out + c[..., i]) * x
        return out + c[..., 0]


def mirrored_curve(curve: Curve) -> Curve:
    """The point reflection -g(-u) of a characteristic g: the curve of a deflection direction whose
    sign a mirror image reverses (the same curve when g is odd, e.g. linear or symmetric)."""
    segs = []
    for s in reversed(curve.segments):
        segs.append(Segment(-s.origin, tuple(((-1.0) ** (i + 1)) * c + 0.0 for i, c in enumerate(s.coeffs))))
    limits = tuple(replace(lim, lo=-lim.hi, hi=-lim.lo) for lim in curve.limits)  # the range reflects too
    return Curve(tuple(-k for k in reversed(curve.knots)), tuple(segs), curve.description + " mirrored", limits)


def argument_scaled(curve: Curve, a: float) -> Curve:
    """``u -> curve(a u)`` for ``a > 0``: the same piecewise polynomial on a stretched axis (knots and
    origins divided by ``a``, the degree-i coefficients times ``a^i``), e.g. a power-assist force of
    torsion-bar torque seen as a force of rack deflection (virtual_kc.model.steering)."""
    if not a > 0:
        raise ValueError(f"argument scale {a!r}: expected a positive number")
    segs = tuple(Segment(s.origin / a, tuple(c * a ** i for i, c in enumerate(s.coeffs))) for s in curve.segments)
    limits = tuple(replace(lim, lo=lim.lo / a, hi=lim.hi / a) for lim in curve.limits)
    return Curve(tuple(k / a for k in curve.knots), segs, curve.description + f" (u x {a:g})", limits)
