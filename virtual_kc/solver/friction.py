"""The friction state a solve carries: Jenkins elements, return mapping, the branch's tangent.

Each friction element of a model (:mod:`virtual_kc.model.friction`: a spring of rate ``k`` in
series with a Coulomb slider of ``limit`` F, in parallel with a bushing direction's or a spring
rod's elastic characteristic) has one state variable, the slider position ``s`` (mm or deg). For
a *committed* state ``s_c`` the element's force at deflection ``u`` is the return mapping

    f(u) = clip(k (u - s_c), -F, +F)

-- the trial force ``k (u - s_c)`` when it is within the limit (sticking), else the limit
(slipping). That is exactly the result of a monotonic load increment from the committed state,
and it is a **piecewise-linear function of u** with knots at ``s_c -+ F / k``. So the solver
needs no new equations: :attr:`FrictionState.effective` is the model whose curve banks carry
``elastic + clip(...)`` for the friction directions (the knots merged, the elastic segments'
polynomials kept about their own origins, the Jenkins term added in them), and both backends
(numpy :mod:`.residual`, numba :mod:`.kernel`) evaluate it as any piecewise curve. Their
tangent is the slope of the active segment: ``k`` sticking, 0 slipping -- the consistent tangent
of the branch, so Newton stays quadratic away from the kinks (the step that crosses one takes an
iteration or two more).

The state is committed only when a step has converged (:meth:`FrictionState.committed`, which
:attr:`virtual_kc.solver.result.Equilibrium.friction` calls): ``s`` moves to ``u -+ F / k`` for an
element that slipped, the dissipated energy grows by ``F |ds|``, and a slip in the direction
opposite to the element's last one counts as a reversal. A solve without a start (``from_rest``)
starts from the fresh state (``s = 0``: the design position is unloaded). A model without
friction elements has no :class:`FrictionLayout` and the solver runs exactly as before.

**Force-dependent limits** (a ball joint's ``limit + mu |F| radius``, a strut's ``limit + mu
|F_side|``): a state carries its own limits (:attr:`FrictionState.limit`), and the solver makes
them consistent with the step's own forces by a fixed point around the Newton solve
(:func:`virtual_kc.solver.newton.solve`): solve with the state's limits, compute the limits from
the converged forces (:func:`limits_at`), solve again from there with those limits, until they
change by less than the solver's force tolerance. Each solve is a Newton solve of a piecewise
curve as above; the fixed point converges fast because a friction force changes the joint forces
that set it only a little (a ball joint's ``mu radius`` is a few mm against lever arms of hundreds).
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model.curves import DEGREE, CurveBank

DEG = math.pi / 180.0  # energy of a rotational element: N*mm * deg -> N*mm (per rad)
STICK_TOL = 1e-12  # |trial force| within the limit by this fraction: still sticking (rounding)


@dataclass(frozen=True, eq=False)
class FrictionLayout:
    """A model's friction elements as arrays (one entry per element).

    ``bank``: 0 for a bushing direction, 1 for a spring rod's axial compression; ``channel``: the
    curve's index in that bank (``6 k + d`` for bushing ``k``, direction ``d``; the rod's index);
    ``limit`` (N or N*mm), ``rate`` (N/mm or N*mm/deg); ``energy_factor``: 1, or pi/180 for a
    rotation; ``names``: ``"<bushing>.<direction>"`` or ``"<rod>.axial"``."""

    bank: np.ndarray
    channel: np.ndarray
    limit: np.ndarray
    rate: np.ndarray
    energy_factor: np.ndarray
    names: tuple
    n_entities: int
    bushing_bank: CurveBank = None  # the model's elastic banks
    rod_bank: CurveBank = None
    gain: np.ndarray = None  # limit growth per N of normal force (JenkinsFriction.gain); zeros: constant

    @cached_property
    def rotational(self) -> np.ndarray:
        """True for an element on a bushing's rotation (rx, ry, rz: N*mm), False for a
        translation or a spring rod (N)."""
        return (self.bank == 0) & (self.channel % 6 >= 3)

    @cached_property
    def force_dependent(self) -> bool:
        """True when some element's limit grows with a force (the solver's fixed point is needed)."""
        return self.gain is not None and bool(np.any(self.gain > 0))

    def __len__(self):
        return len(self.names)

    @cached_property
    def templates(self) -> tuple:
        """(bushing bank template or None, rod bank template or None)."""
        b, r = self.bank == 0, self.bank == 1
        return (_BankTemplate(self.bushing_bank, self.channel[b], self.rate[b], self.limit[b]) if b.any() else None,
                _BankTemplate(self.rod_bank, self.channel[r], self.rate[r], self.limit[r]) if r.any() else None)

    @cached_property
    def bushing_rows(self) -> np.ndarray:
        return np.flatnonzero(self.bank == 0)

    @cached_property
    def rod_rows(self) -> np.ndarray:
        return np.flatnonzero(self.bank == 1)


_LAYOUTS = weakref.WeakKeyDictionary()  # model -> FrictionLayout or None


def layout_of(model) -> FrictionLayout | None:
    """The friction elements of ``model`` (None when it has none: then nothing changes)."""
    try:
        return _LAYOUTS[model]
    except KeyError:
        pass
    bank, chan, lim, rate, fac, names, gain = [], [], [], [], [], [], []
    dirs = ("x", "y", "z", "rx", "ry", "rz")
    for k, b in enumerate(model.bushings):
        for el in getattr(b, "friction", ()):
            bank.append(0)
            chan.append(6 * k + el.direction)
            lim.append(el.limit)
            rate.append(el.rate)
            gain.append(el.gain)
            fac.append(DEG if el.direction >= 3 else 1.0)
            names.append(f"{b.name}.{dirs[el.direction]}")
    for r, s in enumerate(model.spring_rods):
        el = getattr(s, "friction", None)
        if el is not None:
            bank.append(1)
            chan.append(r)
            lim.append(el.limit)
            rate.append(el.rate)
            gain.append(el.gain)
            fac.append(1.0)
            names.append(f"{s.name}.axial")
    out = None
    if names:
        out = FrictionLayout(np.array(bank, int), np.array(chan, int), np.array(lim, float), np.array(rate, float),
                             np.array(fac, float), tuple(names), model.layout.n_entities,
                             model.layout.bushing_curves, model.layout.rod_axial,
                             np.array(gain, float))
    _LAYOUTS[model] = out
    return out


def _row_with_friction(knots_row, origins_row, coeffs_row, s, k, F):
    """One curve's knots, origins and coefficients with the Jenkins term of slider ``s`` added:
    the elastic segments keep their polynomials about their own origins; the Jenkins term adds
    -F below ``s - F / k``, ``k (u - s) = k (u - o) + k (o - s)`` between, +F above."""
    kn = [float(v) for v in knots_row if np.isfinite(v)]
    a, b = s - F / k, s + F / k
    merged = sorted(set(kn) | {a, b})
    origins, coeffs = [], []
    for lo in [-np.inf] + merged:
        j = sum(1 for v in kn if v <= lo)  # the elastic segment this one lies in (u >= knot: right)
        o = float(origins_row[j])
        c = np.array(coeffs_row[j], dtype=float)
        if lo < a:
            c[0] -= F
        elif lo < b:
            c[0] += k * (o - s)
            c[1] += k
        else:
            c[0] += F
        origins.append(o)
        coeffs.append(c)
    return merged, origins, coeffs


class _BankTemplate:
    """A curve bank's arrays widened for the friction rows' extra knots, made once per model:
    each state copies them and fills its friction rows. Rows whose elastic curve is one polynomial
    (no knots: every linear or polynomial bushing) are filled vectorised."""

    def __init__(self, base: CurveBank, channels, rates, limits):
        self.base = base
        self.channels = np.asarray(channels, int)
        self.rates = np.asarray(rates, float)
        self.limits = np.asarray(limits, float)
        C, K = base.knots.shape
        n_kn = np.isfinite(base.knots[self.channels]).sum(axis=1) if K else np.zeros(len(self.channels), int)
        K2 = max(K, int(n_kn.max(initial=0)) + 2)
        self.knots = np.full((C, K2), np.inf)
        self.origins = np.zeros((C, K2 + 1))
        self.coeffs = np.zeros((C, K2 + 1, DEGREE + 1))
        self.knots[:, :K] = base.knots
        self.origins[:, :K + 1] = base.origins
        self.coeffs[:, :K + 1] = base.coeffs
        self.simple = n_kn == 0
        m = self.simple
        sc = self.channels[m]
        self.simple_channels = sc
        self.general = np.flatnonzero(~m)
        # a simple row's three segments: the elastic polynomial about its origin plus -F, the
        # Jenkins line, +F; only the line's constant term and the two knots depend on the state
        o = base.origins[sc, 0].copy()
        c = base.coeffs[sc, 0].copy()  # (n, D+1)
        k, F = self.rates[m], self.limits[m]
        for j in range(3):
            self.origins[sc, j] = o
            self.coeffs[sc, j] = c
        self.coeffs[sc, 0, 0] = c[:, 0] - F
        self.coeffs[sc, 2, 0] = c[:, 0] + F
        self.coeffs[sc, 1, 1] = c[:, 1] + k
        self.line_c0 = c[:, 0] + k * o  # + (-k s) per state
        self.simple_c0 = c[:, 0]
        self.simple_k = k
        self.simple_half = F / k
        self.origins[sc, 3:] = 0.0
        self.coeffs[sc, 3:] = 0.0
        self.origins.setflags(write=False)  # shared by every state's bank when no row has knots

    def bank(self, sliders, limits=None) -> CurveBank:
        """The bank of a state: sliders ``sliders``, limits ``limits`` (None: the template's)."""
        knots, coeffs = self.knots.copy(), self.coeffs.copy()
        origins = self.origins if not len(self.general) else self.origins.copy()
        sl = np.asarray(sliders, float)
        lims = self.limits if limits is None else np.asarray(limits, float)
        sc = self.simple_channels
        if len(sc):
            s = sl[self.simple]
            half = self.simple_half
            if limits is not None:  # a state's own limits: the two constant segments and the knots
                F = lims[self.simple]
                half = F / self.simple_k
                coeffs[sc, 0, 0] = self.simple_c0 - F
                coeffs[sc, 2, 0] = self.simple_c0 + F
            knots[sc, 0] = s - half
            knots[sc, 1] = s + half
            coeffs[sc, 1, 0] = self.line_c0 - self.simple_k * s
        for i in self.general:  # an elastic curve with knots (tables, stops, clearances)
            ch = int(self.channels[i])
            kn, o, co = _row_with_friction(self.base.knots[ch], self.base.origins[ch], self.base.coeffs[ch],
                                           float(sl[i]), float(self.rates[i]), float(lims[i]))
            knots[ch, :] = np.inf
            knots[ch, :len(kn)] = kn
            origins[ch, :] = 0.0
            origins[ch, :len(o)] = o
            coeffs[ch] = 0.0
            coeffs[ch, :len(co)] = co
        bank = object.__new__(CurveBank)
        for name, val in (("knots", knots), ("origins", origins), ("coeffs", coeffs)):
            if val is not self.origins:
                val.setflags(write=False)
            object.__setattr__(bank, name, val)
        object.__setattr__(bank, "curves", self.base.curves)  # the elastic characteristics (validity checks)
        object.__setattr__(bank, "simple", False)
        return bank


def _copy_with(obj, **changes):
    """A shallow copy of a frozen dataclass instance with some fields replaced (no __init__ or
    checks run again: the parts are the original's, already validated)."""
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    return new


@dataclass(frozen=True, eq=False)
class FrictionState:
    """The committed state of a model's friction elements (the model itself stays immutable).

    ``model``: the model as loaded (without state); ``slider``: each element's slider position
    (mm or deg, the element's deflection axis); ``slip``: the direction of its last slip (+1, -1,
    0 = not yet slipped); ``reversals``: slips against the previous one so far; ``dissipated_Nmm``:
    the energy the elements have dissipated since the fresh state (N*mm = mJ); ``limits``: each
    element's limit in this state (None: the layout's constant limits; a force-dependent element's
    limit is the one of the step that committed the state, see :func:`limits_at`)."""

    model: object
    slider: np.ndarray
    slip: np.ndarray
    reversals: np.ndarray
    dissipated_Nmm: float = 0.0
    limits: np.ndarray = None

    @property
    def limit(self) -> np.ndarray:
        """Each element's limit in this state (N or N*mm)."""
        return self.layout.limit if self.limits is None else self.limits

    def with_limits(self, limits) -> "FrictionState":
        """The same sliders with other limits (the force-dependent fixed point's next try)."""
        return FrictionState(self.model, self.slider, self.slip, self.reversals, self.dissipated_Nmm,
                             np.asarray(limits, float))

    @property
    def layout(self) -> FrictionLayout:
        return layout_of(self.model)

    @cached_property
    def effective(self):
        """The model whose characteristics include the elements' return-mapped forces for this
        state: what the solver solves (and what its result's details are computed with)."""
        fl = self.layout
        L = self.model.layout
        tb, tr = fl.templates
        lim = self.limits
        bb = tb.bank(self.slider[fl.bushing_rows], None if lim is None else lim[fl.bushing_rows]) \
            if tb is not None else L.bushing_curves
        rb = tr.bank(self.slider[fl.rod_rows], None if lim is None else lim[fl.rod_rows]) \
            if tr is not None else L.rod_axial
        return _copy_with(self.model, layout=_copy_with(L, bushing_curves=bb, rod_axial=rb))

    def forces(self, u) -> np.ndarray:
        """The elements' forces (N or N*mm) at deflections ``u`` from this state (return mapping)."""
        fl = self.layout
        return np.clip(fl.rate * (np.asarray(u, float) - self.slider), -self.limit, self.limit)

    def committed(self, u) -> "FrictionState":
        """The state after a converged step that ended at element deflections ``u``."""
        fl = self.layout
        u = np.asarray(u, float)
        lim = self.limit
        trial = fl.rate * (u - self.slider)
        slide = np.abs(trial) > lim * (1.0 + STICK_TOL)
        if not slide.any():
            return self
        sgn = np.sign(trial)
        s_new = np.where(slide, u - sgn * lim / fl.rate, self.slider)
        ds = s_new - self.slider
        d = np.sign(ds).astype(int)
        rev = self.reversals + (slide & (self.slip != 0) & (d != self.slip) & (d != 0))
        slip = np.where(slide & (d != 0), d, self.slip)
        e = float(np.sum(lim * np.abs(ds) * fl.energy_factor))
        return FrictionState(self.model, s_new, slip, rev, self.dissipated_Nmm + e, self.limits)


def fresh_state(model) -> FrictionState:
    """The state of an unloaded model (every slider at the design position)."""
    n = len(layout_of(model))
    return FrictionState(model, np.zeros(n), np.zeros(n, int), np.zeros(n, int), 0.0)


def deflections(fl: FrictionLayout, x, q) -> np.ndarray:
    """The elements' deflections: bushing directions from the local deflections ``q`` (nBu, 6),
    spring rods' compressions from the state ``x``."""
    out = np.empty(len(fl))
    b, r = fl.bushing_rows, fl.rod_rows
    out[b] = np.asarray(q).reshape(-1)[fl.channel[b]]
    out[r] = np.asarray(x)[6 * fl.n_entities + fl.channel[r]]
    return out


def normal_forces(fl: FrictionLayout, model, details) -> np.ndarray:
    """The force each element's limit grows with, from a solve's ``details`` (one state): a
    bushing direction's is the magnitude of the bushing's force (N); a spring rod's its side load,
    the part of its end-2 bushing's force across the rod's axis (N): the rod is loaded at its two
    ends only, so both carry the same side load."""
    out = np.zeros(len(fl))
    Fg = np.asarray(details["Fg"][0].real)
    b, r = fl.bushing_rows, fl.rod_rows
    out[b] = np.linalg.norm(Fg[fl.channel[b] // 6], axis=1)
    if len(r):
        L = model.layout
        rods = fl.channel[r]
        R = np.asarray(details["R"][0].real)[L.rod_entity[rods]]
        axis = -np.einsum("rij,rj->ri", R, L.rod_axis_rel_mm[rods])
        axis /= np.linalg.norm(axis, axis=1)[:, None]
        F2 = Fg[L.rod_end2_bushing[rods]]
        out[r] = np.linalg.norm(F2 - np.einsum("ri,ri->r", F2, axis)[:, None] * axis, axis=1)
    return out


def limits_at(fl: FrictionLayout, model, details) -> np.ndarray:
    """Each element's limit for the forces of ``details``: ``limit + gain * normal force``."""
    return fl.limit + fl.gain * normal_forces(fl, model, details)


def start_state(model, start) -> FrictionState:
    """The state a solve of ``model`` starts from: the committed state of ``start`` when it is a
    result of the same model, else the fresh state."""
    st = getattr(start, "friction_start", None) if start is not None else None
    if st is not None and st.model is model:
        return start.friction
    return fresh_state(model)


__all__ = ["FrictionLayout", "FrictionState", "layout_of", "fresh_state", "start_state", "deflections",
           "normal_forces", "limits_at"]
