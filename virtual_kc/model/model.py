"""The suspension model: loaded once from YAML, validated, then frozen.

A model is a set of **entities** that carry six pose unknowns each (rigid bodies and spring rods),
connected to each other and to the chassis by 6-DOF **bushings**; each spring rod carries a
seventh unknown, its axial deformation (paper Section 2, Eq. 8-9). The chassis (the paper's GRS)
is implicit, and so is the **rack**: a chassis-fixed anchor that translates along the rack axis
by the rack travel (Eq. 74-85).

Units are the paper's and the config's: mm, N, N*mm, deg. The frame is the vehicle frame of the
paper: X forward, Y left, Z up, origin at the front axle centre.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import ConfigError
from .curves import (BALL_JOINT_ROTATION_Nmm_per_deg, RIGID_ROTATION_Nmm_per_deg, RIGID_TRANSLATION_N_per_mm,
                     CurveBank, Curve, add_curves, linear_curve, parse_curve, stop_curve)
from .rotations import matrix_from_angles_deg
from .yamlio import Field, _type_name, document_line, load_yaml, parse_yaml_text

GROUND = "chassis"
RACK = "rack"
DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")
MAX_COORD_mm = 1.0e4  # a hardpoint 10 m from the axle centre is a unit mistake


@dataclass(frozen=True)
class Entity:
    """A rigid body or a spring rod: six pose unknowns about its reference point."""

    name: str
    kind: str  # "body" or "spring_rod"
    reference: str  # hardpoint name of the reference point (the paper's main bushing)
    points: tuple  # hardpoint names carried by this entity


@dataclass(frozen=True)
class Bushing:
    """A 6-DOF bushing between side A and side B at a hardpoint.

    Its local frame is ``orientation`` (3x3, columns = local axes in the GRS, from the X1Z2Y3 angles
    ``orientation_deg``) attached to side A. Deflection is side B relative to side A. A chassis or
    rack side is always side A.
    """

    name: str
    side_a: str
    side_b: str
    at: str
    position_mm: np.ndarray
    orientation_deg: tuple
    orientation: np.ndarray
    curves: tuple  # six Curve objects in DIRECTIONS order
    group: str  # "chassis" when it attaches to chassis or rack, else "wheel" (or as configured)


@dataclass(frozen=True)
class SpringRod:
    """A rod between two end bushings with an axial characteristic Fa(ua).

    ``ua`` is positive in compression (end 2 moves towards end 1, paper Eq. 63-64). The axial force
    is ``axial(ua) + preload_N`` (preload scaled by the load case's preload factor).
    """

    name: str
    ends: tuple  # (end1 hardpoint, end2 hardpoint)
    length_mm: float
    axial: Curve
    preload_N: float
    role: str  # "spring", "trackrod", "link", "strut" (informational, used for channel names)
    end_bushings: tuple  # (bushing at end 1, bushing at end 2)


@dataclass(frozen=True)
class WheelDeclaration:
    carrier: str  # the body whose attitude gives camber, toe and side view angle
    centre: str  # hardpoint of the wheel centre WC
    contact_patch: str  # hardpoint of the contact patch
    radius_mm: float
    width_mm: float


@dataclass(frozen=True, eq=False)
class SuspensionModel:
    """An immutable, validated suspension. Build it with :func:`load_model`.

    The arrays in :attr:`layout` are the index maps the solver uses; the model never changes
    during a solve.
    """

    name: str
    description: str
    file: str
    source_text: str
    side: str  # "left" or "right"
    hardpoints: MappingProxyType  # name -> ndarray(3) design position, mm
    entities: tuple
    bushings: tuple
    spring_rods: tuple
    wheel: WheelDeclaration
    rack_axis: np.ndarray
    layout: "Layout" = field(repr=False)

    # -- convenience ---------------------------------------------------------------------------
    @property
    def side_sign(self) -> int:
        """+1 for a left wheel (outward is +Y), -1 for a right wheel."""
        return 1 if self.side == "left" else -1

    @property
    def n_unknowns(self) -> int:
        return self.layout.n_unknowns

    def entity_index(self, name: str) -> int:
        return self.layout.entity_index[name]

    def bushing(self, name: str) -> Bushing:
        for b in self.bushings:
            if b.name == name:
                return b
        raise KeyError(name)

    def spring_rod(self, name: str) -> SpringRod:
        for s in self.spring_rods:
            if s.name == name:
                return s
        raise KeyError(name)

    def bushing_groups(self) -> list:
        return sorted({b.group for b in self.bushings})

    def with_bushing_scale(self, factor: float, group: str = "chassis", part: str = "all",
                           directions=DIRECTIONS) -> "SuspensionModel":
        """A copy whose bushings of ``group`` have their curves scaled (``part``: all | nonlinear).

        This is the paper's Section 6 parameter K (Eq. 96 scales the fifth-degree term of the
        chassis-side curves: ``part="nonlinear"``).
        """
        if group not in self.bushing_groups() and group != "all":
            raise ValueError(f"no bushing group {group!r}; the model has {', '.join(self.bushing_groups())}")
        new = []
        for b in self.bushings:
            if group == "all" or b.group == group:
                curves = tuple(c.scaled(factor, part) if d in directions else c for c, d in zip(b.curves, DIRECTIONS))
                new.append(replace(b, curves=curves))
            else:
                new.append(b)
        return _assemble(self.name, self.description, self.file, self.source_text, self.side,
                         dict(self.hardpoints), self.entities, tuple(new), self.spring_rods, self.wheel,
                         self.rack_axis)

    def with_rod_axial_scale(self, factor: float, rods: str = "spring") -> "SuspensionModel":
        """A copy whose spring rods named ``rods`` (or with that role) have their axial curve scaled.

        The paper's Section 6 makes the spring "of infinite stiffness" to isolate the bushings:
        ``with_rod_axial_scale(1e4, "spring")``. The preload force is kept.
        """
        hit = [s for s in self.spring_rods if rods in (s.name, s.role)]
        if not hit:
            raise ValueError(f"no spring rod named or with role {rods!r}; the model has "
                             f"{', '.join(s.name for s in self.spring_rods) or 'none'}")
        new = tuple(replace(s, axial=s.axial.scaled(factor)) if s in hit else s for s in self.spring_rods)
        return _assemble(self.name, self.description, self.file, self.source_text, self.side,
                         dict(self.hardpoints), self.entities, self.bushings, new, self.wheel, self.rack_axis)

    def with_parts(self, hardpoints=None, bushings=None, spring_rods=None) -> "SuspensionModel":
        """A copy with some parts replaced, re-assembled once, without reading YAML again.

        ``hardpoints``: {name: [x, y, z] mm} of the points to move (the others stay); bushing
        positions and spring rod lengths follow them. ``bushings`` / ``spring_rods``: full
        replacement tuples (same names and order, e.g. with scaled curves). This is what design
        studies use per variant (well under 1 ms); it keeps the checks a perturbation can break:
        finite coordinates within 10 m of the origin and spring rods at least 1 mm long (a
        ``ValueError`` names the part). The entity topology is unchanged, so the connectivity
        found at load time still holds.
        """
        hp = dict(self.hardpoints)
        bus = tuple(self.bushings if bushings is None else bushings)
        rods = tuple(self.spring_rods if spring_rods is None else spring_rods)
        if hardpoints:
            for n, v in hardpoints.items():
                if n not in hp:
                    raise ValueError(f"no hardpoint {n!r} in the model {self.name!r}")
                a = np.array(v, dtype=float).reshape(3)
                if not np.all(np.isfinite(a)) or np.abs(a).max() > MAX_COORD_mm:
                    raise ValueError(f"hardpoint {n!r} moved to {a.tolist()}: not finite or beyond "
                                     f"{MAX_COORD_mm:g} mm from the origin")
                hp[n] = _frozen(a)
            bus = tuple(replace(b, position_mm=hp[b.at]) if b.at in hardpoints else b for b in bus)
            new_rods = []
            for s in rods:
                if s.ends[0] in hardpoints or s.ends[1] in hardpoints:
                    L = math.dist(hp[s.ends[1]], hp[s.ends[0]])
                    if not L >= 1.0:
                        raise ValueError(f"spring rod {s.name!r} would be {L:.3g} mm long (at least 1 mm)")
                    s = replace(s, length_mm=L)
                new_rods.append(s)
            rods = tuple(new_rods)
        return _assemble(self.name, self.description, self.file, self.source_text, self.side, hp, self.entities,
                         bus, rods, self.wheel, self.rack_axis, reuse=self.layout)

    def with_translational_scale(self, factor: float) -> "SuspensionModel":
        """A copy with every bushing's translational curves scaled (the rigid-link limit test)."""
        m = self
        for g in self.bushing_groups():
            m = m.with_bushing_scale(factor, g, "all", directions=("x", "y", "z"))
        return m


@dataclass(frozen=True, eq=False)
class Layout:
    """Index maps and packed arrays for the vectorised residual."""

    n_entities: int
    n_rods: int
    n_unknowns: int
    entity_index: dict
    ref_mm: np.ndarray  # (nE+2, 3) reference points; rows nE, nE+1 are chassis and rack
    side_entity: np.ndarray  # (nBu, 2) entity index of side A and side B
    side_ua: np.ndarray  # (nBu, 2) index into ua (nR = "none")
    side_inv_len: np.ndarray  # (nBu, 2) 1/L for rod end-2 sides, else 0
    bushing_pos_mm: np.ndarray  # (nBu, 3)
    bushing_rel_mm: np.ndarray  # (nBu, 2, 3) position relative to the side's entity reference
    bushing_R: np.ndarray  # (nBu, 3, 3)
    bushing_curves: CurveBank  # 6*nBu curves, bushing-major
    rod_axial: CurveBank  # nR curves
    rod_preload_N: np.ndarray  # (nR,)
    rod_entity: np.ndarray  # (nR,) entity index of each rod
    rod_end2_bushing: np.ndarray  # (nR,) bushing index at end 2
    rod_end2_sign: np.ndarray  # (nR,) +1 if the rod is side A of that bushing, -1 if side B
    rod_axis_rel_mm: np.ndarray  # (nR, 3) end2 - end1 at design
    incidence: np.ndarray  # (nE+2, nBu, 2) 1 where bushing side s belongs to entity e
    equation_labels: tuple
    unknown_labels: tuple
    max_rate: float  # stiffest translational rate in the model, N/mm
    size_mm: float  # largest hardpoint distance from the origin, mm


# ------------------------------------------------------------------------------------------------
# Loading
# ------------------------------------------------------------------------------------------------
TOP_KEYS = ("name", "description", "units", "side", "hardpoints", "bushing_types", "bodies", "spring_rods",
            "bushings", "rack", "wheel")


def load_model(path) -> SuspensionModel:
    """Load, validate and freeze a suspension model from a YAML file (a path or a bundled name)."""
    from ..resources import bundled_names, resolve_resource
    try:
        p = resolve_resource(str(path), "config")
    except FileNotFoundError:
        raise ConfigError(str(path), None, "<file>", "no such model file",
                          "a model file path or a bundled model name (" + ", ".join(bundled_names("config")) + ")"
                          ) from None
    data, text = load_yaml(p)
    return model_from_data(data, str(p), text)


def model_from_text(text: str, file: str = "<text>") -> SuspensionModel:
    return model_from_data(parse_yaml_text(text, file), file, text)


def model_from_data(data, file: str, text: str = "") -> SuspensionModel:
    root = Field(data, file, document_line(data, text), "")
    root.mapping("a mapping with the fields " + ", ".join(TOP_KEYS))
    root.check_keys(TOP_KEYS, ("name", "units", "side", "hardpoints", "bushings", "wheel"))
    name = root.get("name").text("a model name")
    description = root.get("description", "").value or ""
    if not isinstance(description, str):
        raise root.get("description").error(_type_name(description), "a description text")
    _check_units(root.get("units"))
    side = root.get("side").text("left or right", choices=("left", "right"))

    # hardpoints
    hardpoints = {}
    for hp_name, hp in root.get("hardpoints").mapping("a mapping of hardpoint names to [x, y, z] in mm").items():
        hardpoints[str(hp_name)] = np.array(hp.vector(3, "[x, y, z] in mm, three finite numbers",
                                                      max_abs=MAX_COORD_mm))
    if not hardpoints:
        raise root.get("hardpoints").error("an empty mapping", "at least one hardpoint")

    def point(fld: Field) -> str:
        n = fld.text("a hardpoint name")
        if n not in hardpoints:
            raise fld.error(f"the unknown hardpoint {n!r}", _names_hint("a hardpoint", hardpoints))
        return n

    # bushing types
    types = {}
    if root.has("bushing_types"):
        for tn, tf in root.get("bushing_types").mapping("a mapping of bushing type names").items():
            types[str(tn)] = _parse_stiffness(tf)

    # bodies and rods
    bodies_f = root.get("bodies", {})
    rods_f = root.get("spring_rods", {})
    entity_names = []
    body_specs = {}
    for bn, bf in bodies_f.mapping("a mapping of rigid body names").items():
        bn = str(bn)
        if bn in (GROUND, RACK):
            raise bf.error(f"the reserved name {bn!r}", "a body name other than chassis and rack")
        bf.check_keys(("points", "reference", "description"))
        pts = [point(p) for p in bf.get("points", []).list("a list of hardpoint names")]
        ref = point(bf.get("reference")) if bf.has("reference") else None
        body_specs[bn] = (pts, ref, bf)
        entity_names.append(bn)
    rod_specs = {}
    for rn, rf in rods_f.mapping("a mapping of spring rod names").items():
        rn = str(rn)
        if rn in (GROUND, RACK) or rn in body_specs:
            raise rf.error(f"the name {rn!r} again", "a spring rod name not used by a body, chassis or rack")
        rf.check_keys(("ends", "axial", "preload", "bump_stop", "rebound_stop", "role", "description"),
                      ("ends", "axial"))
        ends_f = rf.get("ends")
        ends = [point(e) for e in ends_f.list("two hardpoint names [end1, end2]", min_len=2)]
        if len(ends) != 2:
            raise ends_f.error(f"a list of {len(ends)} items", "two hardpoint names [end1, end2]")
        L = float(np.linalg.norm(hardpoints[ends[1]] - hardpoints[ends[0]]))
        if L < 1.0:
            raise ends_f.error(f"a spring rod of length {L:.3g} mm", "two distinct ends at least 1 mm apart")
        axial = parse_curve(rf.get("axial"), "N/mm")
        for stop_key, kind in (("bump_stop", "bump"), ("rebound_stop", "rebound")):
            if rf.has(stop_key):
                sf = rf.get(stop_key)
                sf.check_keys(("clearance_mm", "curve"), ("clearance_mm", "curve"))
                cl = sf.get("clearance_mm").number("a non-negative clearance in mm", nonnegative=True, max_abs=1e3)
                axial = add_curves(axial, stop_curve(parse_curve(sf.get("curve"), "N/mm"), cl, kind))
        preload = 0.0
        if rf.has("preload"):
            pf = rf.get("preload")
            pf.mapping("a mapping with force_N or length_mm")
            pf.check_keys(("force_N", "length_mm"))
            if pf.has("force_N") == pf.has("length_mm"):
                raise pf.error("both or neither of force_N and length_mm", "exactly one of force_N, length_mm")
            if pf.has("force_N"):
                preload = pf.get("force_N").number("a preload force in N (compression positive)", max_abs=1e7)
            else:
                lm = pf.get("length_mm").number("a preload compression in mm", max_abs=1e4)
                preload = float(axial(lm))
        role = rf.get("role", "link").text(choices=("spring", "trackrod", "link", "strut"))
        rod_specs[rn] = (ends, L, axial, preload, role, rf)
        entity_names.append(rn)
    if not entity_names:
        raise root.error("no bodies and no spring rods", "at least one rigid body or spring rod")

    # bushings
    bushings_f = root.get("bushings").mapping("a mapping of bushing names")
    bushings = []
    seen_sides = {}
    valid_sides = [GROUND, RACK] + entity_names
    for bu_name, bf in bushings_f.items():
        bu_name = str(bu_name)
        bf.check_keys(("connects", "at", "orientation_deg", "stiffness", "group", "description"),
                      ("connects", "at", "stiffness"))
        cf = bf.get("connects")
        items = cf.list("two names [side A, side B] of bodies, spring rods, chassis or rack", min_len=2)
        if len(items) != 2:
            raise cf.error(f"a list of {len(items)} items", "two names [side A, side B]")
        sides = []
        for it in items:
            n = it.text("a body, spring rod, chassis or rack name")
            if n not in valid_sides:
                raise it.error(f"the unknown element {n!r}", _names_hint("an element", valid_sides))
            sides.append(n)
        if sides[0] == sides[1]:
            raise cf.error(f"{sides[0]!r} on both sides", "two different elements")
        if sides[1] in (GROUND, RACK):
            if sides[0] in (GROUND, RACK):
                raise cf.error("chassis or rack on both sides", "at most one chassis or rack side")
            sides = [sides[1], sides[0]]
        at = point(bf.get("at"))
        ang = (0.0, 0.0, 0.0)
        if bf.has("orientation_deg"):
            of = bf.get("orientation_deg")
            ang = of.vector(3, "three X1Z2Y3 angles [about x, about y, about z] in degrees", max_abs=360.0)
            _reject_radians(of, ang)
        stiff_f = bf.get("stiffness")
        if isinstance(stiff_f.value, str):
            tn = stiff_f.value
            if tn == "rigid":
                curves = _shorthand("rigid")
            elif tn == "ball_joint":
                curves = _shorthand("ball_joint")
            elif tn in types:
                curves = types[tn]
            else:
                raise stiff_f.error(f"the unknown bushing type {tn!r}",
                                    _names_hint("a bushing type", ["rigid", "ball_joint"] + list(types)))
        else:
            curves = _parse_stiffness(stiff_f)
        for s in sides:
            if s in rod_specs:
                ends = rod_specs[s][0]
                if at not in ends:
                    raise bf.get("at").error(f"the hardpoint {at!r}, not an end of spring rod {s!r}",
                                             f"one of its ends {ends[0]!r} or {ends[1]!r}")
                key = (s, at)
                if key in seen_sides:
                    raise bf.get("at").error(f"a second bushing at end {at!r} of spring rod {s!r}",
                                             f"one bushing per rod end (the first is {seen_sides[key]!r})")
                seen_sides[key] = bu_name
        default_group = "chassis" if sides[0] in (GROUND, RACK) else "wheel"
        group = bf.get("group", default_group).text("a group name")
        bushings.append(Bushing(bu_name, sides[0], sides[1], at, _frozen(hardpoints[at]), ang,
                                _frozen(matrix_from_angles_deg(ang)), tuple(curves), group))
    if not bushings:
        raise bushings_f.error("an empty mapping", "at least one bushing")

    # entities
    entities = []
    per_entity_bushings = {n: [] for n in entity_names}
    for b in bushings:
        for s in (b.side_a, b.side_b):
            if s in per_entity_bushings:
                per_entity_bushings[s].append(b)
    spring_rods = []
    for n in entity_names:
        if n in body_specs:
            pts, ref, bf = body_specs[n]
            bu = per_entity_bushings[n]
            if not bu:
                raise bf.error(f"a body {n!r} that no bushing connects", "at least one bushing on every body")
            allp = list(dict.fromkeys(pts + [b.at for b in bu]))
            ref = ref or bu[0].at
            if ref not in allp:
                allp.insert(0, ref)
            entities.append(Entity(n, "body", ref, tuple(allp)))
        else:
            ends, L, axial, preload, role, rf = rod_specs[n]
            eb = []
            for e in ends:
                key = (n, e)
                if key not in seen_sides:
                    raise rf.get("ends").error(f"no bushing at end {e!r} of spring rod {n!r}",
                                               "a bushing at each end of a spring rod")
                eb.append(seen_sides[key])
            entities.append(Entity(n, "spring_rod", ends[0], tuple(ends)))
            spring_rods.append(SpringRod(n, tuple(ends), L, axial, preload, role, tuple(eb)))

    # wheel
    wf = root.get("wheel")
    wf.check_keys(("carrier", "centre", "contact_patch", "radius_mm", "width_mm"),
                  ("carrier", "centre", "contact_patch"))
    carrier = wf.get("carrier").text("the name of the wheel carrier body")
    if carrier not in body_specs:
        raise wf.get("carrier").error(f"the unknown body {carrier!r}", _names_hint("a rigid body", body_specs))
    wc = point(wf.get("centre"))
    cp = point(wf.get("contact_patch"))
    wheel = WheelDeclaration(carrier, wc, cp,
                             wf.get("radius_mm", float(hardpoints[wc][2] - hardpoints[cp][2])).number(
                                 "a positive wheel radius in mm", positive=True, max_abs=2000),
                             wf.get("width_mm", 200.0).number("a positive width in mm", positive=True, max_abs=2000))
    for i, e in enumerate(entities):
        if e.name == carrier:
            extra = [p for p in (wc, cp) if p not in e.points]
            entities[i] = replace(e, points=e.points + tuple(extra))

    rack_axis = np.array([0.0, 1.0, 0.0])
    if root.has("rack"):
        rf = root.get("rack")
        rf.check_keys(("axis",))
        ax = np.array(rf.get("axis", [0, 1, 0]).vector(3, "a direction [x, y, z]"))
        norm = math.hypot(*ax)  # np.linalg.norm overflows to inf for 1e200 and the axis became zero
        if norm < 1e-9:
            raise rf.get("axis").error("a zero vector", "a non-zero direction")
        rack_axis = ax / norm

    _check_connected(entities, bushings, root)
    model = _assemble(name, description, file, text, side, hardpoints, tuple(entities), tuple(bushings),
                      tuple(spring_rods), wheel, _frozen(rack_axis))
    _check_not_a_mechanism(model, root)
    return model


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _names_hint(what, names) -> str:
    names = sorted(str(n) for n in names)
    shown = ", ".join(names[:12]) + (" ..." if len(names) > 12 else "")
    return f"{what} defined in the file ({shown})"


def _check_units(uf: Field):
    uf.mapping("units: {length: mm, force: N, angle: deg}")
    uf.check_keys(("length", "force", "moment", "angle"))
    want = {"length": "mm", "force": "N", "moment": "N*mm", "angle": "deg"}
    for k, v in want.items():  # a wrong unit (length: m) is the real mistake; report it before a missing one
        if uf.has(k):
            got = uf.get(k).text(f"{v}")
            if got.replace("·", "*").replace(" ", "") not in (v, v.replace("*", "")):
                raise uf.get(k).error(f"the unit {got!r}", f"{v} (config files use the paper's units: mm, N, N*mm, deg)")
    uf.check_keys(("length", "force", "moment", "angle"), ("length", "force", "angle"))


def _reject_radians(fld: Field, ang):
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


def _shorthand(kind: str):
    t = linear_curve(RIGID_TRANSLATION_N_per_mm)
    r = linear_curve(RIGID_ROTATION_Nmm_per_deg if kind == "rigid" else BALL_JOINT_ROTATION_Nmm_per_deg)
    return (t, t, t, r, r, r)


def _parse_stiffness(fld: Field):
    if isinstance(fld.value, str):
        return _shorthand(fld.text(choices=("rigid", "ball_joint")))
    fld.mapping("a mapping of the six directions x, y, z (N/mm) and rx, ry, rz (N*mm/deg), or rigid / ball_joint")
    fld.check_keys(DIRECTIONS + ("description",), DIRECTIONS)
    return tuple(parse_curve(fld.get(d), "N/mm" if d in ("x", "y", "z") else "N*mm/deg") for d in DIRECTIONS)


def _check_connected(entities, bushings, root: Field):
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
        raise root.get("bushings").error(f"no elastic path to the chassis from {', '.join(floating)}",
                                         "every body and spring rod connected to the chassis through bushings")


def _check_not_a_mechanism(model: SuspensionModel, root: Field):
    from ..solver.residual import tangent_stiffness
    J = tangent_stiffness(model)
    try:
        if not np.all(np.isfinite(J)):
            raise np.linalg.LinAlgError
        s = np.linalg.svd(J, compute_uv=False)
    except np.linalg.LinAlgError:  # an overflowing characteristic; the SVD below would fail too
        raise root.get("bushings").error("a stiffness matrix with non-finite entries at the design position",
                                         "characteristics with finite forces and rates") from None
    if not np.all(np.isfinite(s)) or s[-1] <= 1e-13 * s[0]:
        _, _, vt = np.linalg.svd(J)
        v = vt[-1]
        lab = model.layout.unknown_labels
        top = [lab[i] for i in np.argsort(-np.abs(v))[:3]]
        raise root.get("bushings").error(
            f"a mechanism: the stiffness matrix is singular at the design position (free motion in {', '.join(top)})",
            "bushings that restrain every body and spring rod in all six directions")


def _assemble(name, description, file, text, side, hardpoints, entities, bushings, spring_rods, wheel, rack_axis,
              reuse: "Layout | None" = None):
    """The frozen model and its solver layout. ``reuse``: the layout of a model with the same
    entities, bushings and rods in the same order, whose curve banks (and stiffest rate) are taken
    over where the curves are the same objects (a hardpoint perturbation rebuilds no curve bank)."""
    hardpoints = {k: v if isinstance(v, np.ndarray) and not v.flags.writeable else _frozen(v)
                  for k, v in hardpoints.items()}
    nE = len(entities)
    nR = len(spring_rods)
    eidx = {e.name: i for i, e in enumerate(entities)}
    eidx_all = dict(eidx)
    eidx_all[GROUND] = nE
    eidx_all[RACK] = nE + 1
    ref = np.zeros((nE + 2, 3))
    for i, e in enumerate(entities):
        ref[i] = hardpoints[e.reference]
    rod_of = {s.name: k for k, s in enumerate(spring_rods)}
    nBu = len(bushings)
    side_entity = np.zeros((nBu, 2), dtype=int)
    side_ua = np.full((nBu, 2), nR, dtype=int)
    side_inv_len = np.zeros((nBu, 2))
    rel = np.zeros((nBu, 2, 3))
    pos = np.zeros((nBu, 3))
    Rb = np.zeros((nBu, 3, 3))
    curves = []
    incidence = np.zeros((nE + 2, nBu, 2))
    for k, b in enumerate(bushings):
        pos[k] = b.position_mm
        Rb[k] = b.orientation
        curves.extend(b.curves)
        for s, sname in enumerate((b.side_a, b.side_b)):
            e = eidx_all[sname]
            side_entity[k, s] = e
            incidence[e, k, s] = 1.0
            rel[k, s] = b.position_mm - ref[e] if e < nE else b.position_mm
            if sname in rod_of:
                rod = spring_rods[rod_of[sname]]
                if b.at == rod.ends[1]:
                    side_ua[k, s] = rod_of[sname]
                    side_inv_len[k, s] = 1.0 / rod.length_mm
    bidx = {b.name: k for k, b in enumerate(bushings)}
    rod_entity = np.array([eidx[s.name] for s in spring_rods], dtype=int)
    rod_end2_bushing = np.array([bidx[s.end_bushings[1]] for s in spring_rods], dtype=int)
    rod_end2_sign = np.array([1.0 if bushings[bidx[s.end_bushings[1]]].side_a == s.name else -1.0
                              for s in spring_rods])
    rod_axis = np.array([hardpoints[s.ends[1]] - hardpoints[s.ends[0]] for s in spring_rods]).reshape(nR, 3)
    eq_labels, un_labels = [], []
    for e in entities:
        for d in ("Fx", "Fy", "Fz"):
            eq_labels.append(f"{e.name} force balance {d} (N)")
        for d in ("Mx", "My", "Mz"):
            eq_labels.append(f"{e.name} moment balance {d} (N*mm)")
        for d in ("x", "y", "z"):
            un_labels.append(f"{e.name} translation {d}")
        for d in ("x", "y", "z"):
            un_labels.append(f"{e.name} rotation about {d}")
    for s in spring_rods:
        eq_labels.append(f"{s.name} axial balance (N)")
        un_labels.append(f"{s.name} axial deformation")
    if (reuse is not None and len(reuse.bushing_curves.curves) == len(curves)
            and all(a is b for a, b in zip(reuse.bushing_curves.curves, curves))):
        bank, max_rate = reuse.bushing_curves, reuse.max_rate
    else:
        bank = CurveBank(tuple(curves))
        # the slope at zero of every translational curve (Curve.slope_at_zero), in one vectorised call
        h = 1e-6
        trans = np.tile(np.array([True, True, True, False, False, False]), nBu)
        slopes = (bank.evaluate(np.full(len(curves), h)) - bank.evaluate(np.full(len(curves), -h))) / (2 * h)
        max_rate = float(np.max(np.abs(slopes[trans])))
    rod_curves = tuple(s.axial for s in spring_rods)
    if (reuse is not None and len(reuse.rod_axial.curves) == len(rod_curves)
            and all(a is b for a, b in zip(reuse.rod_axial.curves, rod_curves))):
        rod_bank = reuse.rod_axial
    else:
        rod_bank = CurveBank(rod_curves)
    size = float(max(np.linalg.norm(v) for v in hardpoints.values()))
    layout = Layout(
        n_entities=nE, n_rods=nR, n_unknowns=6 * nE + nR, entity_index=MappingProxyType(eidx),
        ref_mm=_frozen(ref), side_entity=side_entity, side_ua=side_ua, side_inv_len=_frozen(side_inv_len),
        bushing_pos_mm=_frozen(pos), bushing_rel_mm=_frozen(rel), bushing_R=_frozen(Rb),
        bushing_curves=bank,
        rod_axial=rod_bank,
        rod_preload_N=_frozen([s.preload_N for s in spring_rods]),
        rod_entity=rod_entity, rod_end2_bushing=rod_end2_bushing, rod_end2_sign=_frozen(rod_end2_sign),
        rod_axis_rel_mm=_frozen(rod_axis), incidence=_frozen(incidence),
        equation_labels=tuple(eq_labels), unknown_labels=tuple(un_labels),
        max_rate=float(max_rate), size_mm=max(size, 1.0))
    for arr in (side_entity, side_ua, rod_entity, rod_end2_bushing):
        arr.setflags(write=False)
    return SuspensionModel(name, description, file, text, side, MappingProxyType(hardpoints), entities, bushings,
                           spring_rods, wheel, rack_axis, layout)
