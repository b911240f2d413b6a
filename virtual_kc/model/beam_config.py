"""The ``beams:`` block of a model file: each beam's fields validated and expanded into node bodies
and segment bushings of the builder (the formulation: :mod:`virtual_kc.model.beams`)."""
from __future__ import annotations

import numpy as np

from .beams import BEAM_GROUP, Beam, segments_of
from .builder import names_hint
from .curves import MAX_RATE
from .elements import Bushing, GROUND, RACK, frozen_array
from .yamlio import Field

BEAM_KEYS = ("connects", "ends", "y_axis", "section", "material", "elements", "description")
STIFFNESS_KEYS = ("EA_N", "EI_y_Nmm2", "EI_z_Nmm2", "GJ_Nmm2", "GA_y_N", "GA_z_N", "description")
GEOMETRY_KEYS = ("A_mm2", "I_y_mm4", "I_z_mm4", "J_mm4", "shear_area_y_mm2", "shear_area_z_mm2", "description")
MAX_STIFFNESS = 1.0e18  # N or N*mm^2: a beam this stiff is a unit mistake
MAX_ELEMENTS = 50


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
    sec = parse_section(fld)
    n_el = fld.get("elements", 1).integer("a whole number of elements from 1 to 50", minimum=1)
    if n_el > MAX_ELEMENTS:
        raise fld.get("elements").error(f"the number {n_el}", f"a whole number of elements from 1 to {MAX_ELEMENTS}")
    R, ang, curves, node_xyz, mid_xyz, kmax = segments_of(p0, p1, ey, sec, n_el)
    if kmax > MAX_RATE:
        raise fld.get("section").error(
            f"a segment rate of {kmax:.3g} (N/mm or N*mm/deg; {n_el} element(s) of {L / n_el:.4g} mm)",
            f"segment rates up to {MAX_RATE:g}: fewer elements, a softer section, or a rigid joint")
    used = {bu.name for bu in b.bushings}
    nodes, segs = [], []
    chain = [sides[0]]
    for i in range(1, n_el):
        node = f"{name}_node{i}"
        b.new_element(fld, node, "beam node")
        b.new_hardpoint(fld, node, node_xyz[i - 1])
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
        b.new_hardpoint(fld, mid, mid_xyz[j])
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
                sec["EI_z_Nmm2"], sec["GJ_Nmm2"], sec["GA_y_N"], sec["GA_z_N"], tuple(float(v) for v in ey))


def add_beams(b, fld: Field):
    """Every beam of a ``beams:`` block into the builder ``b`` (its ``beams`` list)."""
    for bn, bf in fld.mapping("a mapping of beam names").items():
        b.beams.append(expand_beam(b, str(bn), bf))
