"""The builder of a corner model from its YAML: hardpoints, bushing types, bodies, spring rods, wheels and the rack, each field validated as it is read."""
from __future__ import annotations

from dataclasses import replace
import numpy as np
from ..errors import ConfigError
from .friction import parse_bushing_friction, parse_rod_friction
from .inertia import MassProperties, parse_end_masses, parse_inertia
from .curves import BALL_JOINT_ROTATION_Nmm_per_deg, RIGID_ROTATION_Nmm_per_deg, RIGID_TRANSLATION_N_per_mm, add_curves, linear_curve, parse_curve, stop_curve
from .rotations import matrix_from_angles_deg
from .tyre import tyre_rate
from .yamlio import Field, did_you_mean
from .checks import check_connected, check_not_a_mechanism, near_mechanism_warnings, reject_radians, parse_spin_axis, parse_steering_axis
from .elements import Bushing, DIRECTIONS, Entity, GROUND, RACK, SpringRod, WheelDeclaration
from .model import MAX_COORD_mm, SuspensionModel, assemble_model, frozen_array

METRES_LIMIT_mm = 10.0  # every hardpoint of a file within this of the origin: the file is in metres
JOINT_RATE_N_per_mm = 5.0e4  # a bushing at least this stiff in translation is a joint, not rubber
ROTATIONAL_RATIO_mm2_per_deg = 0.04  # rubber's stiffest rotational rate (N*mm/deg) per N/mm, at least
JOINT_DISTANCE_mm = 300.0  # a joint this far from every other point of its body is suspicious



class ModelBuilder:
    """The elements of a model as they are read: from one file, or from the corners of an axle
    file plus the elements it adds. One set of rules for both (a corner is read exactly as a
    single-corner file is)."""

    def __init__(self, root: Field):
        self.root = root
        self.hardpoints = {}
        self.types = {}
        self.body_specs = {}  # name -> (points, reference or None, Field or None)
        self.rod_specs = {}  # name -> (ends, length, axial, preload, role, Field or None)
        self.rod_friction = {}  # name -> axial JenkinsFriction (virtual_kc.model.friction)
        self.entity_names = []
        self.bushings = []
        self.seen_sides = {}  # (spring rod, end hardpoint) -> bushing name
        self.wheels = []
        self.element_wheel = {}
        self.bars = []
        self.beams = []  # Beam (virtual_kc.model.beams), expanded into node bodies and segment bushings
        self.steering = None  # elements.SteeringSystem of a steering: block (virtual_kc.model.steering)
        self.inertias = {}  # element name -> MassProperties (optional blocks; modal analysis uses them)
        self.bushing_fields = {}  # bushing name -> its Field (the warnings name it)
        self.warnings = []  # load-time warnings (virtual_kc.model.checks): one line each, as an error's

    def warn(self, fld: Field, found: str, expected: str):
        self.warnings.append(str(ConfigError(fld.file, fld.line, fld.path or "<top level>", found, expected)))

    # -- names -------------------------------------------------------------------------------------
    def point(self, fld: Field) -> str:
        n = fld.text("a hardpoint name")
        if n not in self.hardpoints:
            raise fld.error(f"the unknown hardpoint {n!r}", names_hint("a hardpoint", self.hardpoints, n))
        return n

    def new_hardpoint(self, fld: Field, name: str, xyz):
        """Add a hardpoint the builder makes (an anti-roll bar's centre), refusing a name in use."""
        if name in self.hardpoints:
            raise fld.error(f"the hardpoint name {name!r} again", "a hardpoint name not used by a corner")
        self.hardpoints[name] = frozen_array(xyz)

    def new_element(self, fld: Field, name: str, what: str):
        """Check a new element's name (``what`` names its kind in the error): not reserved, not in use."""
        if name in (GROUND, RACK):
            raise fld.error(f"the reserved name {name!r}", f"a {what} name other than chassis and rack")
        if name in self.body_specs or name in self.rod_specs:
            raise fld.error(f"the name {name!r} again", f"a {what} name not used by a body, spring rod, chassis or rack")

    # -- sections of a file ------------------------------------------------------------------------
    def add_hardpoints(self, fld: Field, required: bool = False):
        m = fld.mapping("a mapping of hardpoint names to [x, y, z] in mm")
        for hp_name, v in m.value.items():
            # the common case, three plain numbers within range, without a Field per value (a file of
            # 10^5 hardpoints); anything else takes Field.vector, which names what is wrong
            if (isinstance(v, list) and len(v) == 3 and all(type(x) in (int, float) for x in v)
                    and all(abs(x) <= MAX_COORD_mm for x in v)):
                name = str(hp_name)
                if name in self.hardpoints:
                    self.new_hardpoint(m.get(hp_name), name, v)  # raises: the name again
                self.hardpoints[name] = frozen_array(v)
                continue
            hp = m.get(hp_name)
            self.new_hardpoint(hp, str(hp_name), hp.vector(3, "[x, y, z] in mm, three finite numbers",
                                                           max_abs=MAX_COORD_mm))
        if required and not self.hardpoints:
            raise fld.error("an empty mapping", "at least one hardpoint")

    def add_types(self, fld: Field):
        for tn, tf in fld.mapping("a mapping of bushing type names").items():
            self.types[str(tn)] = parse_stiffness(tf)
            self.check_rotational_rates(tf, self.types[str(tn)], f"the bushing type {str(tn)!r}")

    def add_bodies(self, fld: Field):
        for bn, bf in fld.mapping("a mapping of rigid body names").items():
            bn = str(bn)
            if bn in (GROUND, RACK):
                raise bf.error(f"the reserved name {bn!r}", "a body name other than chassis and rack")
            if bn in self.body_specs or bn in self.rod_specs:
                raise bf.error(f"the name {bn!r} again", "a body name not used by a corner")
            bf.check_keys(("points", "reference", "inertia", "description"))
            pts = [self.point(p) for p in bf.get("points", []).list("a list of hardpoint names")]
            ref = self.point(bf.get("reference")) if bf.has("reference") else None
            self.body_specs[bn] = (pts, ref, bf)
            if bf.has("inertia"):
                self.inertias[bn] = parse_inertia(bf.get("inertia"), self.hardpoints)
            self.entity_names.append(bn)

    def add_rods(self, fld: Field):
        for rn, rf in fld.mapping("a mapping of spring rod names").items():
            rn = str(rn)
            if rn in (GROUND, RACK) or rn in self.body_specs or rn in self.rod_specs:
                raise rf.error(f"the name {rn!r} again", "a spring rod name not used by a body, chassis or rack")
            rf.check_keys(("ends", "axial", "preload", "bump_stop", "rebound_stop", "role", "inertia",
                           "end_masses_kg", "friction", "description"), ("ends", "axial"))
            ends_f = rf.get("ends")
            ends = [self.point(e) for e in ends_f.list("two hardpoint names [end1, end2]", min_len=2)]
            if len(ends) != 2:
                raise ends_f.error(f"a list of {len(ends)} items", "two hardpoint names [end1, end2]")
            L = float(np.linalg.norm(self.hardpoints[ends[1]] - self.hardpoints[ends[0]]))
            if L < 1.0:
                raise ends_f.error(f"a spring rod of length {L:.3g} mm", "two distinct ends at least 1 mm apart")
            axial = parse_curve(rf.get("axial"), "N/mm")
            for stop_key, kind in (("bump_stop", "bump"), ("rebound_stop", "rebound")):
                if rf.has(stop_key):
                    sf = rf.get(stop_key)
                    sf.check_keys(("clearance_mm", "curve", "travel_mm"), ("clearance_mm", "curve"))
                    cl = sf.get("clearance_mm").number("a non-negative clearance in mm", nonnegative=True,
                                                       max_abs=1e3)
                    travel = None
                    if sf.has("travel_mm"):  # physical travel beyond the clearance (see virtual_kc.analysis.validity)
                        travel = sf.get("travel_mm").number("a positive travel in mm beyond the clearance",
                                                            positive=True, max_abs=1e4)
                    axial = add_curves(axial, stop_curve(parse_curve(sf.get("curve"), "N/mm"), cl, kind, travel))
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
            self.rod_specs[rn] = (ends, L, axial, preload, role, rf)
            if rf.has("friction"):
                fr = parse_rod_friction(rf.get("friction"))
                if fr is not None:
                    self.rod_friction[rn] = fr
            if rf.has("inertia") or rf.has("end_masses_kg"):
                hp = self.hardpoints
                mp = parse_inertia(rf.get("inertia"), hp) if rf.has("inertia") else None
                em = parse_end_masses(rf.get("end_masses_kg")) if rf.has("end_masses_kg") else (0.0, 0.0)
                self.inertias[rn] = replace(mp, end_masses_kg=em) if mp is not None else \
                    MassProperties(0.0, hp[ends[0]].copy(), np.zeros((3, 3)), em)
            self.entity_names.append(rn)

    def curves_of(self, stiff_f: Field):
        """The six curves of a stiffness field: a ``bushing_types`` name or an inline mapping."""
        if isinstance(stiff_f.value, str):
            tn = stiff_f.value
            if tn in ("rigid", "ball_joint"):
                return stiffness_shorthand(tn)
            if tn in self.types:
                return self.types[tn]
            raise stiff_f.error(f"the unknown bushing type {tn!r}",
                                names_hint("a bushing type", ["rigid", "ball_joint"] + list(self.types), tn))
        return parse_stiffness(stiff_f)

    def add_bushings(self, fld: Field):
        names = {b.name for b in self.bushings}
        for bu_name, bf in fld.items():
            bu_name = str(bu_name)
            if bu_name in names:
                raise bf.error(f"the bushing name {bu_name!r} again", "a bushing name not used by a corner")
            bf.check_keys(("connects", "at", "orientation_deg", "stiffness", "group", "friction", "description"),
                          ("connects", "at", "stiffness"))
            cf = bf.get("connects")
            items = cf.list("two names [side A, side B] of bodies, spring rods, chassis or rack", min_len=2)
            if len(items) != 2:
                raise cf.error(f"a list of {len(items)} items", "two names [side A, side B]")
            valid_sides = [GROUND, RACK] + self.entity_names
            sides = []
            for it in items:
                n = it.text("a body, spring rod, chassis or rack name")
                if n not in valid_sides:
                    raise it.error(f"the unknown element {n!r}", names_hint("an element", valid_sides, n))
                sides.append(n)
            if sides[0] == sides[1]:
                raise cf.error(f"{sides[0]!r} on both sides", "two different elements")
            if sides[1] in (GROUND, RACK):
                if sides[0] in (GROUND, RACK):
                    raise cf.error("chassis or rack on both sides", "at most one chassis or rack side")
                sides = [sides[1], sides[0]]
            at = self.point(bf.get("at"))
            ang = (0.0, 0.0, 0.0)
            if bf.has("orientation_deg"):
                of = bf.get("orientation_deg")
                ang = of.vector(3, "three X1Z2Y3 angles [about x, about y, about z] in degrees", max_abs=360.0)
                reject_radians(of, ang)
            curves = self.curves_of(bf.get("stiffness"))
            default_group = "chassis" if sides[0] in (GROUND, RACK) else "wheel"
            group = bf.get("group", default_group).text("a group name")
            if not isinstance(bf.get("stiffness").value, str):
                self.check_rotational_rates(bf.get("stiffness"), curves, f"the bushing {bu_name!r}")
            self.bushing_fields[bu_name] = bf.get("at")
            friction = parse_bushing_friction(bf.get("friction")) if bf.has("friction") else ()
            self.add_bushing(Bushing(bu_name, sides[0], sides[1], at, frozen_array(self.hardpoints[at]), ang,
                                      frozen_array(matrix_from_angles_deg(ang)), tuple(curves), group, friction),
                              bf.get("at"))
            names.add(bu_name)

    def add_bushing(self, b: Bushing, at_f: Field | None):
        """Add one bushing (from the file or made by the builder, e.g. an anti-roll bar's pivots)."""
        for s in (b.side_a, b.side_b):
            if s in self.rod_specs:
                ends = self.rod_specs[s][0]
                if b.at not in ends:
                    raise at_f.error(f"the hardpoint {b.at!r}, not an end of spring rod {s!r}",
                                     f"one of its ends {ends[0]!r} or {ends[1]!r}")
                key = (s, b.at)
                if key in self.seen_sides:
                    raise at_f.error(f"a second bushing at end {b.at!r} of spring rod {s!r}",
                                     f"one bushing per rod end (the first is {self.seen_sides[key]!r})")
                self.seen_sides[key] = b.name
        self.bushings.append(b)

    def add_wheel(self, wf: Field, name: str, side: str | None):
        keys = ("carrier", "centre", "contact_patch", "radius_mm", "width_mm", "steering_axis",
                "static_camber_deg", "static_toe_deg", "spin_axis", "tyre")
        if side is None:
            wf.check_keys(keys + ("side",), ("carrier", "centre", "contact_patch", "side"))
            side = wf.get("side").text("left or right", choices=("left", "right"))
        else:
            wf.check_keys(keys, ("carrier", "centre", "contact_patch"))
        carrier = wf.get("carrier").text("the name of the wheel carrier body")
        if carrier not in self.body_specs:
            raise wf.get("carrier").error(f"the unknown body {carrier!r}", names_hint("a rigid body", self.body_specs, carrier))
        wc = self.point(wf.get("centre"))
        cp = self.point(wf.get("contact_patch"))
        hp = self.hardpoints
        y = float(hp[wc][1])
        if (side == "left" and y < 0) or (side == "right" and y > 0):
            sf = wf.get("side") if wf.has("side") else (self.root.get("side") if self.root.has("side") else wf)
            other = "right" if side == "left" else "left"
            raise sf.error(f"side: {side} with the wheel centre {wc!r} at Y = {y:g} mm (Y is left-positive, so a "
                           f"wheel at {'-' if y < 0 else '+'}Y is a {other} wheel; every sign would flip)",
                           f"side: {other}, or the hardpoints of a {side} corner (mirror the Y coordinates)")
        if wf.has("radius_mm"):
            r = float(wf.get("radius_mm").value) if isinstance(wf.get("radius_mm").value, (int, float)) else None
            h = float(hp[wc][2] - hp[cp][2])
            if r is not None and r > 0 and abs(h - r) > 0.1 * r:
                self.warn(wf.get("radius_mm"), f"radius_mm: {r:g} with the wheel centre {wc!r} {h:.4g} mm above the "
                          f"contact patch {cp!r} ({abs(h - r) / r:.0%} off)",
                          "a wheel centre about one loaded radius above the contact patch (within 10 %): "
                          "check both points' Z and the radius")
        self.wheels.append(WheelDeclaration(
            carrier, wc, cp,
            wf.get("radius_mm", float(hp[wc][2] - hp[cp][2])).number("a positive wheel radius in mm", positive=True,
                                                                      max_abs=2000),
            wf.get("width_mm", 200.0).number("a positive width in mm", positive=True, max_abs=2000), name, side,
            parse_steering_axis(wf, carrier, self.body_specs, self.rod_specs, self.bushings, self.point, hp),
            *parse_spin_axis(wf, side, wc, self.point, hp), tyre_vertical_rate_N_per_mm=tyre_rate(wf)))

    # -- corners of an axle ----------------------------------------------------------------------
    def add_corner(self, corner: SuspensionModel, fld: Field):
        """Take over the elements of a loaded (validated, renamed, maybe mirrored) corner model."""
        for k, v in corner.hardpoints.items():
            self.new_hardpoint(fld, k, v)
        for e in corner.entities:
            self.new_element(fld, e.name, "corner element")
        for e in corner.entities:
            if e.kind == "body":
                self.body_specs[e.name] = (list(e.points), e.reference, None)
            if e.inertia is not None:
                self.inertias[e.name] = e.inertia
            self.entity_names.append(e.name)
        for r in corner.spring_rods:
            self.rod_specs[r.name] = (list(r.ends), r.length_mm, r.axial, r.preload_N, r.role, None)
            if r.friction is not None:
                self.rod_friction[r.name] = r.friction
        names = {b.name for b in self.bushings}
        for b in corner.bushings:
            if b.name in names:
                raise fld.error(f"the bushing name {b.name!r} again", "corners whose names are made distinct (suffix)")
            self.add_bushing(b, None)
        self.wheels.extend(corner.wheels)
        self.beams.extend(corner.beams)  # already expanded into the corner's bodies and bushings
        self.element_wheel.update(corner.element_wheel)
        self.warnings.extend(corner.load_warnings)

    # -- checks of what a user writes ------------------------------------------------------------
    def check_metres(self, fld: Field, names):
        """Coordinates that look like metres: every hardpoint of the file within
        :data:`METRES_LIMIT_mm` of the origin (a suspension in mm has its wheel centre hundreds of
        mm out; the same one in metres, under 1). An error: every length would be 1000x short."""
        pts = [self.hardpoints[n] for n in names]
        if len(pts) < 2:
            return
        big = max(float(np.abs(p).max()) for p in pts)
        if big < METRES_LIMIT_mm:
            raise fld.error(f"every hardpoint within {METRES_LIMIT_mm:g} mm of the origin (the largest coordinate "
                            f"is {big:g}): coordinates in metres", "coordinates in mm (units: {length: mm}): "
                            "multiply them by 1000")

    def check_rotational_rates(self, fld: Field, curves, what: str):
        """A warning for rotational rates that look like N*m/deg (1000x too soft): a rubber bushing
        (translational rates below :data:`JOINT_RATE_N_per_mm`) whose stiffest rotational rate in
        N*mm/deg is below :data:`ROTATIONAL_RATIO_mm2_per_deg` times its stiffest translational
        rate in N/mm, i.e. as if all its rubber sat within about 1.5 mm of its centre. Joints (rigid
        in translation, free or nearly free in rotation) and all-free rotations are not flagged."""
        kt = max(abs(c.slope_at_zero()) for c in curves[:3])
        kr = max(abs(c.slope_at_zero()) for c in curves[3:])
        if 0 < kt < JOINT_RATE_N_per_mm and 0 < kr < ROTATIONAL_RATIO_mm2_per_deg * kt:
            self.warn(fld, f"{what} whose stiffest rotational rate is {kr:g} N*mm/deg against {kt:g} N/mm in "
                      "translation (as if all its rubber sat within about 1.5 mm of its centre)",
                      "rotational rates in N*mm/deg (1 N*m/deg = 1000 N*mm/deg): were they written in N*m/deg?")

    def _check_joint_distances(self, entities):
        """A warning for a joint far from the rest of its body: a body of three or more points
        whose joint point is more than :data:`JOINT_DISTANCE_mm` from every other point of the
        body and either on the other side of the car (every other point of the body more than
        50 mm to the other side of the centre plane: a right drop link on the left knuckle) or
        more than twice as far as those points are from each other. A two-point body (a link) is
        as long as it is; a long wishbone's ball joint (460 mm from its pivots on the racing
        double wishbone) is within twice its span, so 300 mm alone would flag bundled models."""
        hp = self.hardpoints
        for e in entities:
            if e.kind != "body":
                continue
            pts = list(dict.fromkeys(e.points))
            if len(pts) < 3:
                continue
            for b in self.bushings:
                if e.name not in (b.side_a, b.side_b) or b.name not in self.bushing_fields:
                    continue  # a corner's own bushings were checked with the corner file
                others = [p for p in pts if p != b.at]
                if len(others) < 2:
                    continue
                d = min(float(np.linalg.norm(hp[p] - hp[b.at])) for p in others)
                span = max(float(np.linalg.norm(hp[p] - hp[q])) for i, p in enumerate(others) for q in others[i + 1:])
                y = float(hp[b.at][1])
                across = abs(y) > 50.0 and all(float(hp[p][1]) * y < 0 and abs(float(hp[p][1])) > 50.0
                                               for p in others)
                if d > JOINT_DISTANCE_mm and (across or d > 2.0 * span):
                    near = min(others, key=lambda p: float(np.linalg.norm(hp[p] - hp[b.at])))
                    fld = self.bushing_fields[b.name]
                    self.warnings.append(str(ConfigError(
                        fld.file, fld.line, fld.path or "<top level>",
                        f"the joint {b.name!r} at {b.at!r} on the body {e.name!r}, {d:.0f} mm from its nearest other "
                        f"point {near!r} (the body's other points span {span:.0f} mm)",
                        "a joint on the body it belongs to: check the body it connects and its point (the other corner's?)")))

    # -- the finished model ----------------------------------------------------------------------
    def finish(self, name, description, file, text, rack_axis, vehicle=None, corner_sources=()) -> SuspensionModel:
        entities = []
        per_entity = {n: [] for n in self.entity_names}
        for b in self.bushings:
            for s in (b.side_a, b.side_b):
                if s in per_entity:
                    per_entity[s].append(b)
        spring_rods = []
        carriers = {}
        for w in self.wheels:
            carriers.setdefault(w.carrier, []).extend([w.centre, w.contact_patch])
        for n in self.entity_names:
            if n in self.body_specs:
                pts, ref, bf = self.body_specs[n]
                bu = per_entity[n]
                if not bu:
                    raise bf.error(f"a body {n!r} that no bushing connects", "at least one bushing on every body")
                allp = list(dict.fromkeys(pts + [b.at for b in bu]))
                ref = ref or bu[0].at
                if ref not in allp:
                    allp.insert(0, ref)
                allp += [p for p in dict.fromkeys(carriers.get(n, ())) if p not in allp]
                entities.append(Entity(n, "body", ref, tuple(allp), self.inertias.get(n)))
            else:
                ends, L, axial, preload, role, rf = self.rod_specs[n]
                eb = []
                for e in ends:
                    key = (n, e)
                    if key not in self.seen_sides:
                        raise rf.get("ends").error(f"no bushing at end {e!r} of spring rod {n!r}",
                                                   "a bushing at each end of a spring rod")
                    eb.append(self.seen_sides[key])
                entities.append(Entity(n, "spring_rod", ends[0], tuple(ends), self.inertias.get(n)))
                spring_rods.append(SpringRod(n, tuple(ends), L, axial, preload, role, tuple(eb),
                                             self.rod_friction.get(n)))
        check_connected(entities, self.bushings, self.root)
        wheels = tuple(self.wheels)
        ew = dict(self.element_wheel)
        if len(wheels) == 1:
            ew = {n: wheels[0].name for n in [e.name for e in entities] + [b.name for b in self.bushings]}
        for n in [e.name for e in entities] + [b.name for b in self.bushings]:
            ew.setdefault(n, "")
        self._check_joint_distances(entities)
        model = assemble_model(name, description, file, text, wheels[0].side, self.hardpoints, tuple(entities),
                          tuple(self.bushings), tuple(spring_rods), wheels, frozen_array(rack_axis),
                          anti_roll_bars=tuple(self.bars), beams=tuple(self.beams), element_wheel=ew, vehicle=vehicle,
                          corner_sources=corner_sources, load_warnings=tuple(dict.fromkeys(self.warnings)),
                          steering=self.steering)
        check_not_a_mechanism(model, self.root)
        if not corner_sources:  # an axle's corners were checked as corner files
            near = near_mechanism_warnings(model, self.root)
            if near:
                object.__setattr__(model, "load_warnings", tuple(dict.fromkeys(model.load_warnings + tuple(near))))
        return model


def frame_along(axis) -> tuple:
    """``(R, k)``: the bushing frame closest to the vehicle frame whose local axis ``k`` (0 x, 1 y,
    2 z: the one nearest to ``axis``) points along ``axis``: the smallest rotation taking that
    vehicle axis onto it (so its X1Z2Y3 angles stay far from their 90-degree limit)."""
    d = np.asarray(axis, float) / np.linalg.norm(axis)
    k = int(np.argmax(np.abs(d)))
    if d[k] < 0:
        d = -d
    e = np.eye(3)[k]
    v = np.cross(e, d)
    c = float(e @ d)
    V = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    R = np.eye(3) + V + V @ V / (1.0 + c)  # Rodrigues: rotates e onto d
    return R, k


def names_hint(what, names, name=None) -> str:
    """``a hardpoint defined in the file (A, B, ...)`` and, for a misspelt ``name``, the nearest
    of them: `` (did you mean 'B'?)``."""
    names = sorted(str(n) for n in names)
    shown = ", ".join(names[:12]) + (" ..." if len(names) > 12 else "")
    return f"{what} defined in the file ({shown})" + (did_you_mean(name, names) if name is not None else "")


def stiffness_shorthand(kind: str):
    t = linear_curve(RIGID_TRANSLATION_N_per_mm)
    r = linear_curve(RIGID_ROTATION_Nmm_per_deg if kind == "rigid" else BALL_JOINT_ROTATION_Nmm_per_deg)
    return (t, t, t, r, r, r)


def parse_stiffness(fld: Field):
    if isinstance(fld.value, str):
        return stiffness_shorthand(fld.text(choices=("rigid", "ball_joint")))
    fld.mapping("a mapping of the six directions x, y, z (N/mm) and rx, ry, rz (N*mm/deg), or rigid / ball_joint")
    fld.check_keys(DIRECTIONS + ("description",), DIRECTIONS)
    return tuple(parse_curve(fld.get(d), "N/mm" if d in ("x", "y", "z") else "N*mm/deg") for d in DIRECTIONS)
