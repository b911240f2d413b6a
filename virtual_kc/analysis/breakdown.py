"""The wheel rate and the roll stiffness broken down by element, at one solved state.

The method is the anti-roll bar's share (``bar_roll_stiffness``, docs/axles.md) applied to every
element: in a conservative system whose only work input is the wheel pads, the rate is the second
derivative of the stored energy along the motion x (one wheel's or both wheels' bump, or the roll),

    K = d^2 E / dx^2 = sum_e (d f_e / dx) . (d u_e / dx)  +  sum_e f_e . d^2 u_e / dx^2,

f_e and u_e each element's force and deflection (a bushing's six local components, a spring
rod's axial force and compression). The first sum holds the **energy terms**, one per element:
k_e,eff (d u_e / dx)^2, what the element's stiffness contributes with everything in series with
it. The second is the **preload geometry** term: the forces the elements already carry (the
spring preload, the static wheel load) turning with the linkage. It vanishes where nothing is
loaded (the design position without preload), and it is reported as what the energy terms leave
of the total: the shares sum to the total exactly.

Everything is exact at the state (no finite differences): the motion is the suspension's tangent
response with the contact patches' vertical travel prescribed (the wheel pads' own compliance
left out, as a rig's wheel rate is per travel of the contact patch: the pad force per mm the
patch rises), and each element's derivatives are a complex step of the residual along it.

- wheel rate (N/mm): every wheel's contact patch up by the same travel; on an axle the figures
  are per wheel (the axle's energy divided by the number of wheels);
- roll stiffness (N*m/deg), an axle of a left and a right wheel: the left patch down and the right
  one up by t/2 per rad (t the design track), the roll of ``roll_angle_deg``; the total is
  d roll_moment / d roll_angle.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..solver import LoadCase, solve
from ..model.equations import evaluate
from .compliance import suspension_action, suspension_tangent

H = 1e-30  # complex step
_ROT = math.pi / 180.0  # a rotational deflection in deg -> rad (its moment is in N*mm)


def element_kinds(model) -> dict:
    """``{element name: kind}``: ``spring`` (spring rods of role spring or strut: a McPherson strut's
    axial characteristic is its coil spring), ``bar`` (an anti-roll bar's torsion bushing),
    ``link`` (the other spring rods: trackrods, links, drop links), ``beam`` (a beam's segments,
    virtual_kc.model.beams), ``bushing`` (every other bushing, the bars' pivots and joints included)."""
    torsion = {b.torsion_bushing for b in model.anti_roll_bars}
    segments = {s for bm in model.beams for s in bm.segments}
    out = {}
    for r in model.spring_rods:
        out[r.name] = "spring" if r.role in ("spring", "strut") else "link"
    for b in model.bushings:
        out[b.name] = "bar" if b.name in torsion else ("beam" if b.name in segments else "bushing")
    return out


def _pad_gradients(model, U, action):
    """(G, C): the generalized force of a unit upward force at each pad's contact patch (N, P) and
    the patches' vertical travel per unknown (P, N), from complex steps of the pad targets."""
    k = np.asarray(action.act_rate_N_per_mm, float)
    P = len(k)
    Uc = U.astype(complex)[None, :]
    G = np.empty((U.size, P))
    for i in range(P):
        t = np.asarray(action.act_target_mm, complex).copy()
        t[i] += 1j * H
        G[:, i] = evaluate(model, Uc, replace(action, act_target_mm=t))[0].imag / H / k[i]
    return G, k


def _patch_travel(model, U, action, dU):
    """d (each pad's contact-patch vertical travel) along ``dU`` (mm per unit of dU)."""
    Uc = (U + 1j * H * dU).astype(complex)[None, :]
    _, det = evaluate(model, Uc, action, details=True)
    return -det["act_force_N"][0].imag / H / np.asarray(action.act_rate_N_per_mm, float)


def breakdown_at(result, motion: str = "bounce") -> dict:
    """The breakdown at a converged :class:`~virtual_kc.solver.result.Equilibrium` whose every wheel
    stands on a pad. ``motion``: ``"bounce"`` (wheel rate, N/mm) or ``"roll"`` (roll stiffness,
    N*m/deg; an axle of a left and a right wheel). Returns ``{"total", "unit", "elements": {name:
    {"kind", "value"}}, "groups": {...}, "preload_geometry", "parasitic", "energy_sum"}``."""
    model = result.model
    U = np.asarray(result.x, float)
    action = result.action
    wheels = list(model.wheels)
    if action.act_entity is None or len(action.act_entity) != len(wheels):
        raise ValueError("the breakdown needs every wheel on a pad (a wheel_travel_mm state)")
    G, k = _pad_gradients(model, U, action)
    Js = suspension_tangent(result)
    A = -np.linalg.solve(Js, G)  # the motion per unit pad force at each patch
    F = np.column_stack([_patch_travel(model, U, action, A[:, j]) for j in range(len(wheels))])
    if motion == "bounce":
        dz = np.ones(len(wheels))
        norm, unit = 1.0 / len(wheels), "N/mm"  # per wheel
    elif motion == "roll":
        pair = model.left_right_wheels
        if pair is None:
            raise ValueError("a roll breakdown needs an axle of one left and one right wheel")
        Lw, Rw = pair
        t = float(model.hardpoints[Lw.contact_patch][1] - model.hardpoints[Rw.contact_patch][1])
        dz = np.array([-0.5 * t if w is Lw else 0.5 * t for w in wheels])  # mm per rad of roll
        norm, unit = _ROT / 1000.0, "N*m/deg"  # N*mm per rad -> N*m per deg
    else:
        raise ValueError(f"unknown motion {motion!r}")
    dlam = np.linalg.solve(F, dz)
    v = A @ dlam
    total = float(dlam @ dz) * norm
    sa = suspension_action(result)
    _, det = evaluate(model, (U + 1j * H * v).astype(complex)[None, :], sa, details=True)
    dq, df = det["q"][0].imag / H, det["f_loc"][0].imag / H
    dua, dax = det["ua"][0].imag / H, det["axial_N"][0].imag / H
    kinds = element_kinds(model)
    w_rot = np.array([1.0, 1.0, 1.0, _ROT, _ROT, _ROT])
    elements = {}
    for j, b in enumerate(model.bushings):
        elements[b.name] = {"kind": kinds[b.name], "value": float(np.sum(df[j] * dq[j] * w_rot)) * norm}
    for j, r in enumerate(model.spring_rods):
        elements[r.name] = {"kind": kinds[r.name], "value": float(dax[j] * dua[j]) * norm}
    energy = math.fsum(e["value"] for e in elements.values())
    groups = {}
    for name, e in elements.items():
        key = {"spring": "springs", "bar": "anti-roll bars", "link": "links", "beam": "beams"}.get(e["kind"])
        if key is None:
            b = model.bushing(name)
            key = f"bushings ({b.group})"
        groups[key] = groups.get(key, 0.0) + e["value"]
    geometry = total - energy
    parasitic = total - groups.get("springs", 0.0) - groups.get("anti-roll bars", 0.0) - groups.get("beams", 0.0)
    return {"total": total, "unit": unit, "motion": motion, "elements": elements,
            "groups": {k: groups[k] for k in sorted(groups)}, "energy_sum": energy,
            "preload_geometry": geometry, "parasitic": parasitic}


def design_breakdown(model, motion: str = "bounce", preload_factor: float = 1.0):
    """:func:`breakdown_at` at the design position (every pad at travel 0, the spring preloads
    scaled by ``preload_factor``), or None when the state does not converge."""
    r = solve(model, LoadCase(wheel_travel_mm={w.name: 0.0 for w in model.wheels}, preload_factor=preload_factor))
    if not r.converged:
        return None
    return breakdown_at(r, motion)





def breakdown_meta(model, report_names, preload_factor: float = 1.0):
    """``summary.json`` ``model.breakdown_design``: the design-state breakdown of what a run
    reports, ``{"wheel_rate": ..., "roll_stiffness": ...}`` (:func:`design_breakdown`): the wheel
    rate's when it reports ``wheel_rate``, the roll stiffness's when it reports ``roll_stiffness``
    on an axle of a left and a right wheel; None when it reports neither (or nothing converges)."""
    out = {}
    for name, motion in (("wheel_rate", "bounce"), ("roll_stiffness", "roll")):
        if name not in report_names or (motion == "roll" and model.left_right_wheels is None):
            continue
        try:
            b = design_breakdown(model, motion, preload_factor)
        except (ValueError, np.linalg.LinAlgError):
            b = None
        if b is not None:
            b["preload_factor"] = float(preload_factor)
            out[name] = b
    return out or None
__all__ = ["element_kinds", "breakdown_at", "design_breakdown", "breakdown_meta"]
