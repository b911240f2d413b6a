"""Checks of a model as it is built: units, connectivity, the design state's stiffness (a mechanism is an error, a near-mechanism a warning) and the wheel's axes (steering axis, spin axis), each naming the file and field it is about."""
from __future__ import annotations

import math
from dataclasses import replace
import numpy as np
from .wheel_axes import spin_axis_from_angles, static_angles_deg
from .yamlio import Field
from .elements import GROUND, RACK, WheelDeclaration


def check_units(uf: Field):
    uf.mapping("units: {length: mm, force: N, angle: deg}")
    uf.check_keys(("length", "force", "moment", "angle"))
    want = {"length": "mm", "force": "N", "moment": "N*mm", "angle": "deg"}
    for k, v in want.items():  # a wrong unit (length: m) is the real mistake; report it before a missing one
        if uf.has(k):
            got = uf.get(k).text(f"{v}")
            if got.replace("·", "*").replace(" ", "") not in (v, v.replace("*", "")):
                raise uf.get(k).error(f"the unit {got!r}", f"{v} (config files use the paper's units: mm, N, N*mm, deg)")
    uf.check_keys(("length", "force", "moment", "angle"), ("length", "force", "angle"))


def reject_radians(fld: Field, ang):
    """Angles like 1.5708 or 3.1416 are radians typed into a degree field."""
    for a in ang:
        if a == 0:
            continue
        for k in (1, 2, 3, 4, 6):
            for m in (1, 2, 3, 4):
                r = m * math.pi / k
                if abs(abs(a) - r) < 2e-3 and abs(abs(a) - round(abs(a))) > 1e-3:
                    raise fld.error(f"the angle {a!r}, which looks like radians ({m}*pi/{k})",
                                    "angles in degrees (orientation_deg)")


def parse_steering_axis(wf: Field, carrier, body_specs, rod_specs, bushings, point, hardpoints) -> tuple:
    """``wheel.steering_axis``: [upper, lower] hardpoints of the carrier or of an element bushed to it."""
    if not wf.has("steering_axis"):
        return ()
    af = wf.get("steering_axis")
    items = af.list("two hardpoint names [upper, lower] on the steering axis", min_len=2)
    if len(items) != 2:
        raise af.error(f"a list of {len(items)} items", "two hardpoint names [upper, lower] on the steering axis")
    near = {carrier}  # the carrier and every element (not the chassis or the rack) bushed to it
    for b in bushings:
        if carrier in (b.side_a, b.side_b):
            near.update(n for n in (b.side_a, b.side_b) if n not in (GROUND, RACK))
    carried = {}
    for n in near:
        if n in body_specs:
            carried.update((p, n) for p in body_specs[n][0])
        elif n in rod_specs:
            carried.update((p, n) for p in rod_specs[n][0])
    carried.update((b.at, b.side_b) for b in bushings if b.side_a in near or b.side_b in near)
    names = []
    for it in items:
        n = point(it)
        if n not in carried and n not in (wf.value.get("centre"), wf.value.get("contact_patch")):
            raise it.error(f"the hardpoint {n!r}, which neither the carrier {carrier!r} nor an element bushed to it carries",
                           "a point of the wheel carrier (ball joint) or of an element bushed to it (strut top mount)")
        names.append(n)
    d = float(np.linalg.norm(hardpoints[names[0]] - hardpoints[names[1]]))
    if d < 1.0:
        raise af.error(f"two points {d:.3g} mm apart", "two distinct points at least 1 mm apart")
    if hardpoints[names[0]][2] <= hardpoints[names[1]][2]:
        raise af.error(f"the upper point {names[0]!r} not above the lower point {names[1]!r}",
                       "[upper, lower]: the first point higher (Z) than the second")
    return tuple(names)


def parse_spin_axis(wf: Field, side: str, centre: str, point, hardpoints) -> tuple:
    """``(spin_axis, spin_axis_point)`` of a wheel: the outward unit spin axis from
    ``static_camber_deg`` / ``static_toe_deg`` or from ``spin_axis: HARDPOINT`` (outboard of the
    wheel centre), or ``(None, "")`` when the wheel declares neither (the carrier's Y axis)."""
    by_angle = [k for k in ("static_camber_deg", "static_toe_deg") if wf.has(k)]
    s = 1 if side == "left" else -1
    if wf.has("spin_axis"):
        if by_angle:
            raise wf.get(by_angle[0]).error(f"{by_angle[0]} together with spin_axis",
                                            "either spin_axis (a hardpoint) or static_camber_deg / static_toe_deg")
        af = wf.get("spin_axis")
        name = point(af)
        d = np.asarray(hardpoints[name], float) - np.asarray(hardpoints[centre], float)
        length = float(np.linalg.norm(d))
        if not length > 1.0:
            raise af.error(f"the hardpoint {name!r}, {length:g} mm from the wheel centre {centre!r}",
                           "a second point on the spin axis, at least 1 mm from the wheel centre")
        if not s * d[1] > 0.0:
            raise af.error(f"the hardpoint {name!r}, inboard of the wheel centre {centre!r} "
                           f"(Y {hardpoints[name][1]:g} against {hardpoints[centre][1]:g} mm on a {side} wheel)",
                           "a point on the spin axis outboard of the wheel centre (away from the car)")
        a = d / length
        camber, toe = static_angles_deg(a, s)
        if abs(camber) > 30.0 or abs(toe) > 30.0:
            raise af.error(f"a spin axis at {camber:.3g} deg of camber and {toe:.3g} deg of toe",
                           "a point on the spin axis, near the wheel centre's Y line (|camber|, |toe| up to 30 deg)")
        return tuple(float(v) + 0.0 for v in a), name
    if not by_angle:
        return None, ""
    camber = wf.get("static_camber_deg", 0.0).number("a static camber in deg (ISO 8855: negative top inward)",
                                                     max_abs=30)
    toe = wf.get("static_toe_deg", 0.0).number("a static toe in deg (ISO 8855: positive toe-in)", max_abs=30)
    return tuple(float(v) + 0.0 for v in spin_axis_from_angles(camber, toe, s)), ""


def spin_axis_of_points(w: WheelDeclaration, hardpoints) -> WheelDeclaration:
    """A wheel whose spin axis a hardpoint gives, with the axis taken from the current hardpoints
    (a study that moves that point or the wheel centre turns the axis with them)."""
    if not w.spin_axis_point:
        return w
    d = np.asarray(hardpoints[w.spin_axis_point], float) - np.asarray(hardpoints[w.centre], float)
    a = tuple(float(v) + 0.0 for v in d / np.linalg.norm(d))
    return w if a == w.spin_axis else replace(w, spin_axis=a)


def bushings_field(root: Field) -> Field:
    return root.get("bushings") if root.has("bushings") else root


def check_connected(entities, bushings, root: Field):
    """Every entity needs a path of bushings to the chassis, or it floats free (a mechanism)."""
    grounded = {GROUND, RACK}
    changed = True
    while changed:
        changed = False
        for b in bushings:
            for s, o in ((b.side_a, b.side_b), (b.side_b, b.side_a)):
                if s in grounded and o not in grounded:
                    grounded.add(o)
                    changed = True
    floating = [e.name for e in entities if e.name not in grounded]
    if floating:
        raise bushings_field(root).error(f"no elastic path to the chassis from {', '.join(floating)}",
                                         "every body and spring rod connected to the chassis through bushings")


def check_not_a_mechanism(model, root: Field):
    from .equations import tangent_stiffness
    J = tangent_stiffness(model)
    try:
        if not np.all(np.isfinite(J)):
            raise np.linalg.LinAlgError
        s = np.linalg.svd(J, compute_uv=False)
    except np.linalg.LinAlgError:  # an overflowing characteristic; the SVD below would fail too
        raise bushings_field(root).error("a stiffness matrix with non-finite entries at the design position",
                                         "characteristics with finite forces and rates") from None
    if not np.all(np.isfinite(s)) or s[-1] <= 1e-13 * s[0]:
        _, _, vt = np.linalg.svd(J)
        v = vt[-1]
        lab = model.layout.unknown_labels
        top = [lab[i] for i in np.argsort(-np.abs(v))[:3]]
        raise bushings_field(root).error(
            f"a mechanism: the stiffness matrix is singular at the design position (free motion in {', '.join(top)})",
            "bushings that restrain every body and spring rod in all six directions")


def near_mechanism_warnings(model, root: Field) -> list:
    """Warnings for a near-mechanism at the design position: a wheel's contact patch that yields
    less than :data:`NEAR_MECHANISM_N_per_mm` in its softest direction (the largest eigenvalue
    of its 3x3 translational compliance from the tangent stiffness, no load, no preload), named by
    the motion it makes (the unknowns with the largest share, rotations weighted by 100 mm). The
    bundled models' softest is 32 N/mm (the paper's double wishbone, vertically: its spring); the
    paper's corner without its lower ball joint yields 0.076 N/mm (laterally: the upright rolls)."""
    from .equations import tangent_stiffness
    out = []
    try:
        K = tangent_stiffness(model)
        L = model.layout
        n = K.shape[0]
        for w in model.wheels:
            e = L.entity_index[w.carrier]
            r = model.hardpoints[w.contact_patch] - L.ref_mm[e]
            rhs = np.zeros((n, 3))
            for j in range(3):
                F = np.zeros(3)
                F[j] = 1.0
                rhs[6 * e:6 * e + 3, j] = F
                rhs[6 * e + 3:6 * e + 6, j] = np.cross(r, F)
            dU = -np.linalg.solve(K, rhs)
            C = dU[6 * e:6 * e + 3] + np.cross(dU[6 * e + 3:6 * e + 6].T, r).T  # d CP / d F, mm/N
            lam, vec = np.linalg.eigh(0.5 * (C + C.T))
            if not lam[-1] > 1.0 / NEAR_MECHANISM_N_per_mm:
                continue
            u = vec[:, -1] * (1.0 if vec[np.argmax(np.abs(vec[:, -1])), -1] > 0 else -1.0)
            mode = dU @ vec[:, -1]
            weight = np.abs(mode) * np.array([1.0 if (i < 6 * L.n_entities and i % 6 < 3) or i >= 6 * L.n_entities
                                              else 100.0 for i in range(n)])
            top = [L.unknown_labels[i] for i in np.argsort(-weight)[:2]]
            wheel = f" of the wheel {w.name!r}" if model.is_axle else ""
            out.append(str(bushings_field(root).error(
                f"a near-mechanism at the design position: the contact patch {w.contact_patch!r}{wheel} yields "
                f"{1.0 / lam[-1]:.3g} N/mm along [{u[0]:.2f}, {u[1]:.2f}, {u[2]:.2f}] (mostly {', '.join(top)})",
                "a joint that restrains that motion: is one missing?")))
    except (np.linalg.LinAlgError, ValueError):
        return out
    return out


NEAR_MECHANISM_N_per_mm = 3.0  # a contact patch softer than this in some direction at design: a joint missing?
