"""Beams: a linear elastic beam between two bodies (or a body and the chassis), expanded at load
time into the elements the model already has (``beams:``, docs/model_format.md).

A straight prismatic beam of length L with no load between its nodes is, for its two end nodes,
exactly one 6-DOF spring at its **elastic centre** (the midpoint), attached rigidly to both ends,
with a diagonal stiffness in the beam's own frame (x along the axis, y and z the section's
principal axes):

    axial EA/L, torsion GJ/L, bending rotation EI_y/L (about y) and EI_z/L (about z),
    lateral (along y) 1 / (L^3 / (12 EI_z) + L / GA_y), lateral (along z) 1 / (L^3 / (12 EI_y) + L / GA_z)

(Euler-Bernoulli without shear areas, Timoshenko with them; GA = G times the shear area, i.e.
kappa G A). Clamped at one end, it gives the closed forms of a cantilever: under a tip force P,
v = P L^3 / 3EI (+ P L / GA) and theta = P L^2 / 2EI; under a tip moment M, theta = M L / EI and
v = M L^2 / 2EI; in the two-node form, its stiffness is the 12x12 beam matrix
(tests/test_beam.py). The spring is an ordinary bushing of the model (its deflection measured in
a frame carried by side A, exact under large rigid motion), so the solver, the Jacobian and every
analysis treat a beam as they treat any bushing; only the breakdown names it (kind ``beam``).
``elements: n`` cuts the beam into n such segments, joined by massless node bodies on the axis,
for the deformed shape along the beam (the end-to-end stiffness is the same: no load acts between
the nodes).

Limits: linear section (small deformation, any rigid motion); the axis is the shear-centre line
and the centroid is taken on it (no axial-bending coupling of their offset); St Venant torsion
(no warping restraint: raise GJ to an effective value to include it); uniform section per beam
(a beam of several sections is several beams joined by a body).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from .builder import names_hint
from .curves import MAX_RATE, linear_curve
from .elements import Bushing, GROUND, RACK
from .model import angles_deg, frozen_array
from .yamlio import Field

BEAM_KEYS = ("connects", "ends", "y_axis", "section", "material", "elements", "description")
STIFFNESS_KEYS = ("EA_N", "EI_y_Nmm2", "EI_z_Nmm2", "GJ_Nmm2", "GA_y_N", "GA_z_N", "description")
GEOMETRY_KEYS = ("A_mm2", "I_y_mm4", "I_z_mm4", "J_mm4", "shear_area_y_mm2", "shear_area_z_mm2", "description")
MAX_STIFFNESS = 1.0e18  # N or N*mm^2: a beam this stiff is a unit mistake
MAX_ELEMENTS = 50
BEAM_GROUP = "beam"  # the bushing group of a beam's segments


@dataclass(frozen=True, eq=False)
class Beam:
    """A beam of the model, as the loader expanded it (see the module docstring).

    ``segments`` are the bushings at the segments' midpoints (side A towards end 1), ``nodes`` the
    node bodies between them (``elements - 1`` of them). Section stiffnesses in N and N*mm^2;
    ``GA_y_N`` / ``GA_z_N`` are 0 for Euler-Bernoulli (no shear deformation)."""

    name: str
    side_a: str
    side_b: str
    ends: tuple  # (hardpoint on side A, hardpoint on side B): the axis (shear-centre line)
    segments: tuple  # bushing names, from end 1 to end 2 (side A of each: its end towards its nearer beam end)
    nodes: tuple  # node body names, from end 1 to end 2
    length_mm: float
    EA_N: float
    EI_y_Nmm2: float
    EI_z_Nmm2: float
    GJ_Nmm2: float
    GA_y_N: float = 0.0
    GA_z_N: float = 0.0

    def renamed(self, n, el) -> "Beam":
        """The same beam with names mapped (``n`` for its own names, ``el`` for its sides)."""
        return replace(self, name=n(self.name), side_a=el(self.side_a), side_b=el(self.side_b),
                       ends=tuple(n(e) for e in self.ends), segments=tuple(n(s) for s in self.segments),
                       nodes=tuple(n(s) for s in self.nodes))


def segment_stiffness(L, EA, EIy, EIz, GJ, GAy=0.0, GAz=0.0) -> np.ndarray:
    """The six diagonal rates of one segment of length ``L`` (mm) at its elastic centre, in the
    beam frame: [axial, lateral y, lateral z] in N/mm, [torsion, bending about y, about z] in N*mm/rad."""
    ky = 1.0 / (L ** 3 / (12.0 * EIz) + (L / GAy if GAy > 0 else 0.0))
    kz = 1.0 / (L ** 3 / (12.0 * EIy) + (L / GAz if GAz > 0 else 0.0))
    return np.array([EA / L, ky, kz, GJ / L, EIy / L, EIz / L])


def nearest_frame(B: np.ndarray):
    """``(R, perm)``: the beam frame ``B`` (columns x along the axis, y, z the section axes) with
    its columns reordered and signed into the proper rotation nearest to the vehicle frame
    (largest trace): column i of R is +-B[:, perm[i]]. The bushing's X1Z2Y3 angles then stay far
    from their 90-degree limit (a beam across the car would sit on it), and a linear diagonal
    stiffness does not see the signs."""
    best = None
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            R = B[:, perm] * np.array(signs)
            if np.linalg.det(R) < 0:
                continue
            tr = float(np.trace(R))
            if best is None or tr > best[0] + 1e-12:
                best = (tr, R, perm)
    return best[1], best[2]


def parse_section(fld: Field) -> dict:
    """``section`` (and ``material``) of a beam: stiffnesses, or a material and section geometry."""
    sf = fld.get("section").mapping("a section: {EA_N, EI_y_Nmm2, EI_z_Nmm2, GJ_Nmm2} or, with material, "
                                    "{A_mm2, I_y_mm4, I_z_mm4, J_mm4}")

    def num(f, key, what):
        return f.get(key).number(what, positive=True, max_abs=MAX_STIFFNESS)

    if not fld.has("material"):
        sf.check_keys(STIFFNESS_KEYS, ("EA_N", "EI_y_Nmm2", "EI_z_Nmm2", "GJ_Nmm2"))
        out = {"EA_N": num(sf, "EA_N", "an axial stiffness E*A in N (> 0)"),
               "EI_y_Nmm2": num(sf, "EI_y_Nmm2", "a bending stiffness E*I about the section's y axis in N*mm^2 (> 0)"),
               "EI_z_Nmm2": num(sf, "EI_z_Nmm2", "a bending stiffness E*I about the section's z axis in N*mm^2 (> 0)"),
               "GJ_Nmm2": num(sf, "GJ_Nmm2", "a torsional stiffness G*J in N*mm^2 (> 0)")}
        for key in ("GA_y_N", "GA_z_N"):
            out[key] = num(sf, key, f"a shear stiffness kappa*G*A along the section's {key[3]} axis in N (> 0)") \
                if sf.has(key) else 0.0
        return out
    mf = fld.get("material").mapping("a material: {E_MPa, G_MPa}")
    mf.check_keys(("E_MPa", "G_MPa", "description"), ("E_MPa", "G_MPa"))
    E = mf.get("E_MPa").number("a Young's modulus in MPa (N/mm^2, > 0; steel 210000)", positive=True, max_abs=1e7)
    G = mf.get("G_MPa").number("a shear modulus in MPa (N/mm^2, > 0; steel 80770)", positive=True, max_abs=1e7)
    for key in STIFFNESS_KEYS[:-1]:
        if sf.has(key):
            raise sf.get(key).error(f"{key} together with material",
                                    "with material: section geometry (A_mm2, I_y_mm4, I_z_mm4, J_mm4); "
                                    "without it: section stiffnesses")
    sf.check_keys(GEOMETRY_KEYS, ("A_mm2", "I_y_mm4", "I_z_mm4", "J_mm4"))
    g = {k: num(sf, k, f"a section {what} (> 0)") for k, what in (
        ("A_mm2", "area in mm^2"), ("I_y_mm4", "second moment of area about y in mm^4"),
        ("I_z_mm4", "second moment of area about z in mm^4"), ("J_mm4", "torsion constant in mm^4"))}
    return {"EA_N": E * g["A_mm2"], "EI_y_Nmm2": E * g["I_y_mm4"], "EI_z_Nmm2": E * g["I_z_mm4"],
            "GJ_Nmm2": G * g["J_mm4"],
            **{f"GA_{a}_N": G * num(sf, f"shear_area_{a}_mm2", f"a shear area kappa*A along {a} in mm^2 (> 0)")
               if sf.has(f"shear_area_{a}_mm2") else 0.0 for a in ("y", "z")}}


def expand_beam(b, name: str, fld: Field):
    """A beam of ``beams:`` as node bodies and segment bushings of the builder ``b``
    (:class:`~virtual_kc.model.builder.ModelBuilder`); returns the :class:`Beam`."""
    fld.mapping("a beam: {connects, ends, y_axis, section (and material), elements}")
    fld.check_keys(BEAM_KEYS, ("connects", "ends", "y_axis", "section"))
    cf = fld.get("connects")
    items = cf.list("two names [side A, side B] of bodies or chassis", min_len=2)
    if len(items) != 2:
        raise cf.error(f"a list of {len(items)} items", "two names [side A, side B] of bodies or chassis")
    valid = [GROUND] + list(b.body_specs)
    sides = []
    for it in items:
        n = it.text("a body or chassis name")
        if n not in valid:
            what = "a spring rod" if n in b.rod_specs else ("the rack" if n == RACK else None)
            expected = "a rigid body or chassis (a beam ends on bodies)" if what else \
                names_hint("a rigid body", valid, n)
            raise it.error(what or f"the unknown element {n!r}", expected)
        sides.append(n)
    if sides[0] == sides[1]:
        raise cf.error(f"{sides[0]!r} on both sides", "two different elements")
    ef = fld.get("ends")
    end_items = ef.list("two hardpoint names [end on side A, end on side B]", min_len=2)
    if len(end_items) != 2:
        raise ef.error(f"a list of {len(end_items)} items", "two hardpoint names [end on side A, end on side B]")
    ends = [b.point(e) for e in end_items]
    if sides[1] == GROUND:  # the chassis is side A of every bushing
        sides.reverse()
        ends.reverse()
    hp = b.hardpoints
    p0, p1 = np.asarray(hp[ends[0]], float), np.asarray(hp[ends[1]], float)
    L = float(np.linalg.norm(p1 - p0))
    if L < 1.0:
        raise ef.error(f"a beam of length {L:.3g} mm", "two ends at least 1 mm apart")
    ex = (p1 - p0) / L
    yf = fld.get("y_axis")
    if isinstance(yf.value, str):
        yv = np.asarray(hp[b.point(yf)], float) - 0.5 * (p0 + p1)
    else:
        yv = np.asarray(yf.vector(3, "the section's y axis: a direction [x, y, z] or a hardpoint name"), float)
    n0 = float(np.linalg.norm(yv))
    yv = yv - (yv @ ex) * ex
    if not float(np.linalg.norm(yv)) > 1e-6 * n0:
        raise yf.error("a y axis along the beam axis", "a direction (or a point off the axis) across the beam: "
                       "the section's y axis")
    ey = yv / np.linalg.norm(yv)
    Bf = np.column_stack([ex, ey, np.cross(ex, ey)])
    R, perm = nearest_frame(Bf)
    ang = angles_deg(R)
    sec = parse_section(fld)
    n_el = fld.get("elements", 1).integer("a whole number of elements from 1 to 50", minimum=1)
    if n_el > MAX_ELEMENTS:
        raise fld.get("elements").error(f"the number {n_el}", f"a whole number of elements from 1 to {MAX_ELEMENTS}")
    Ls = L / n_el
    k = segment_stiffness(Ls, sec["EA_N"], sec["EI_y_Nmm2"], sec["EI_z_Nmm2"], sec["GJ_Nmm2"], sec["GA_y_N"],
                          sec["GA_z_N"])
    kmax = max(float(k[:3].max()), float(k[3:].max()) * math.pi / 180.0)
    if kmax > MAX_RATE:
        raise fld.get("section").error(
            f"a segment rate of {kmax:.3g} (N/mm or N*mm/deg; {n_el} element(s) of {Ls:.4g} mm)",
            f"segment rates up to {MAX_RATE:g}: fewer elements, a softer section, or a rigid joint")
    trans = [linear_curve(float(k[perm[i]])) for i in range(3)]
    rot = [linear_curve(float(k[3 + perm[i]]) * math.pi / 180.0) for i in range(3)]  # N*mm/rad -> N*mm/deg
    curves = tuple(trans + rot)
    used = {bu.name for bu in b.bushings}
    nodes, segs = [], []
    chain = [sides[0]]
    for i in range(1, n_el):
        node = f"{name}_node{i}"
        b.new_element(fld, node, "beam node")
        b.new_hardpoint(fld, node, p0 + (i / n_el) * (p1 - p0))
        b.body_specs[node] = ([node], node, fld)
        b.entity_names.append(node)
        nodes.append(node)
        chain.append(node)
    chain.append(sides[1])
    for j in range(n_el):
        seg = name if n_el == 1 else f"{name}_seg{j + 1}"
        if seg in used:
            raise fld.error(f"the bushing name {seg!r} again", "a beam name not used by a bushing")
        mid = f"{seg}_mid"
        b.new_hardpoint(fld, mid, p0 + ((j + 0.5) / n_el) * (p1 - p0))
        # side A is the segment's end nearer the beam's nearer end: from both ends towards the
        # middle, so that a chain of an even number of segments is the same from either end (a
        # segment's deflection is measured in its side A's frame: at finite deformation the two
        # choices differ at second order, and a symmetric twist beam would not be exactly symmetric)
        a_side, b_side = (chain[j], chain[j + 1]) if 2 * j + 1 <= n_el else (chain[j + 1], chain[j])
        b.add_bushing(Bushing(seg, a_side, b_side, mid, frozen_array(hp[mid]), ang, frozen_array(R), curves,
                              BEAM_GROUP), fld)
        segs.append(seg)
    for s, e in zip(sides, ends):  # the ends are points of their bodies (drawn, reported)
        if s in b.body_specs and e not in b.body_specs[s][0]:
            b.body_specs[s][0].append(e)
    return Beam(name, sides[0], sides[1], tuple(ends), tuple(segs), tuple(nodes), L, sec["EA_N"], sec["EI_y_Nmm2"],
                sec["EI_z_Nmm2"], sec["GJ_Nmm2"], sec["GA_y_N"], sec["GA_z_N"])


def add_beams(b, fld: Field):
    """Every beam of a ``beams:`` block into the builder ``b`` (its ``beams`` list)."""
    for bn, bf in fld.mapping("a mapping of beam names").items():
        b.beams.append(expand_beam(b, str(bn), bf))
