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
import weakref
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from .beams import BEAM_GROUP, moved_beam
from .curves import CurveBank
from .checks import spin_axis_of_points
from .elements import Bushing, DIRECTIONS, Entity, GROUND, RACK, SpringRod, WheelDeclaration, frozen_array

MAX_COORD_mm = 1.0e4  # a hardpoint 10 m from the axle centre is a unit mistake
_FREE = weakref.WeakKeyDictionary()  # model -> its free-wheel steering variant (with_steering_free)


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
    wheel: WheelDeclaration  # the first (for a single corner: the only) wheel of ``wheels``
    rack_axis: np.ndarray
    layout: "Layout" = field(repr=False)
    wheels: tuple = ()  # every wheel (WheelDeclaration), in file order; () = (wheel,)
    anti_roll_bars: tuple = ()  # AntiRollBar
    beams: tuple = ()  # Beam (virtual_kc.model.beams): each already a chain of bushings and node bodies
    # element name (body, spring rod, bushing) -> the wheel (corner) it belongs to, "" for none
    element_wheel: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    vehicle: object = None  # VehicleData of the optional ``vehicle:`` block (virtual_kc.model.vehicle), or None
    # an axle file's corner files as read (virtual_kc.model.sources.CornerSource), so that a run
    # folder or a recording holds everything the model was made of (see portable_sources)
    corner_sources: tuple = field(default=(), repr=False)
    # what the loader found suspicious but not wrong (one line each, "file:line: field: found ...;
    # expected ..."), e.g. a rotational rate that looks like N*m/deg: a run lists them in its notes
    load_warnings: tuple = field(default=(), repr=False)
    # the rack-and-pinion steering system of a ``steering:`` block (elements.SteeringSystem), or None:
    # the rack is then the prescribed chassis-fixed anchor (rack travel moves it, docs/steering.md)
    steering: object = None

    def __post_init__(self):
        if not self.wheels:
            object.__setattr__(self, "wheels", (self.wheel,))
        if not self.element_wheel and len(self.wheels) == 1:
            names = [e.name for e in self.entities] + [b.name for b in self.bushings]
            object.__setattr__(self, "element_wheel", MappingProxyType({n: self.wheel.name for n in names}))

    # -- convenience ---------------------------------------------------------------------------
    @property
    def side_sign(self) -> int:
        """+1 for a left wheel (outward is +Y), -1 for a right wheel (of the first wheel)."""
        return 1 if self.side == "left" else -1

    @property
    def is_axle(self) -> bool:
        """True when the model has more than one wheel (then channels carry the wheel's name)."""
        return len(self.wheels) > 1

    def channel_prefix(self, wheel) -> str:
        """The prefix of a wheel's channels and inputs: "" on a single corner, "<name>." on an axle."""
        return f"{wheel.name}." if self.is_axle else ""

    def wheel_named(self, name: str) -> WheelDeclaration:
        for w in self.wheels:
            if w.name == name:
                return w
        raise KeyError(name)

    @property
    def left_right_wheels(self):
        """(left wheel, right wheel) of an axle of exactly one of each (what its roll, Ackermann and
        roll centre need), else None."""
        left = [w for w in self.wheels if w.side == "left"]
        right = [w for w in self.wheels if w.side == "right"]
        return (left[0], right[0]) if len(left) == 1 and len(right) == 1 and len(self.wheels) == 2 else None

    def wheels_addressed(self, selector: str) -> tuple:
        """The wheels an input prefix addresses: a wheel name, ``left`` or ``right`` (by side)."""
        hit = tuple(w for w in self.wheels if w.name == selector)
        return hit or tuple(w for w in self.wheels if w.side == selector)

    @property
    def has_rack(self) -> bool:
        """True when rack travel means something: a bushing on the prescribed rack, or a steering
        system (whose rack body the trackrods end on; rack travel is then its commanded travel)."""
        return self.steering is not None or any(b.side_a == RACK for b in self.bushings)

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
        return self._rebuild(bushings=tuple(new))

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
        return self._rebuild(spring_rods=new)

    def with_parts(self, hardpoints=None, bushings=None, spring_rods=None) -> "SuspensionModel":
        """A copy with some parts replaced, re-assembled once, without reading YAML again.

        ``hardpoints``: {name: [x, y, z] mm} of the points to move (the others stay); bushing
        positions, spring rod lengths and beams (their nodes, segments and rates, from their
        section: virtual_kc.model.beams.moved_beam) follow them. ``bushings`` / ``spring_rods``: full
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
                hp[n] = frozen_array(a)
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
            beams = []
            for bm in self.beams:  # a beam whose end moved: its segments again, from its section
                made = set(bm.nodes) | {f"{g}_mid" for g in bm.segments}
                if made & set(hardpoints):
                    raise ValueError(f"hardpoint {sorted(made & set(hardpoints))[0]!r} is made by the beam {bm.name!r}: "
                                     f"move its ends {bm.ends[0]!r}, {bm.ends[1]!r} instead")
                if bm.ends[0] in hardpoints or bm.ends[1] in hardpoints:
                    bm, points, seg = moved_beam(bm, hp)
                    hp.update(points)
                    bus = tuple(replace(b, position_mm=seg[b.name][0], orientation_deg=seg[b.name][1],
                                        orientation=seg[b.name][2], curves=seg[b.name][3]) if b.name in seg else b
                                for b in bus)
                beams.append(bm)
            return self._rebuild(hardpoints=hp, bushings=bus, spring_rods=rods, beams=tuple(beams), reuse=self.layout)
        return self._rebuild(hardpoints=hp, bushings=bus, spring_rods=rods, reuse=self.layout)

    def with_steering_free(self) -> "SuspensionModel":
        """The rig's free-wheel mode of a model with a steering system (docs/steering.md): the same
        model with the steering gear's axial rate removed (its other five directions stay rigid),
        so that the torsion-bar torque's force on the rack is a prescribed load pair between rack
        and housing (:func:`virtual_kc.solver.loads.to_action`). Cached per model."""
        if self.steering is None:
            raise ValueError(f"the model {self.name!r} has no steering system")
        if self.steering.free:
            return self
        try:
            return _FREE[self]
        except KeyError:
            pass
        from .curves import linear_curve
        st = self.steering
        bus = tuple(replace(b, curves=tuple(linear_curve(0.0) if i == st.axial_direction else c
                                            for i, c in enumerate(b.curves))) if b.name == st.gear_bushing else b
                    for b in self.bushings)
        m = _FREE[self] = self._rebuild(bushings=bus, steering=replace(st, free=True))
        return m

    def with_translational_scale(self, factor: float) -> "SuspensionModel":
        """A copy with every bushing's translational curves scaled (the rigid-link limit test). A
        beam's segments (group ``beam``, virtual_kc.model.beams) are structure, not rubber: kept as
        they are, as the springs are (a twist beam's twist is the axle's roll)."""
        m = self
        for g in self.bushing_groups():
            if g == BEAM_GROUP:
                continue
            m = m.with_bushing_scale(factor, g, "all", directions=("x", "y", "z"))
        return m

    def _rebuild(self, **changes) -> "SuspensionModel":
        """A copy with some of the parts replaced, index maps rebuilt (no YAML is read again)."""
        parts = dict(name=self.name, description=self.description, file=self.file, text=self.source_text,
                     side=self.side, hardpoints=dict(self.hardpoints), entities=self.entities,
                     bushings=self.bushings, spring_rods=self.spring_rods, wheels=self.wheels,
                     rack_axis=self.rack_axis, anti_roll_bars=self.anti_roll_bars, beams=self.beams,
                     element_wheel=dict(self.element_wheel), vehicle=self.vehicle,
                     corner_sources=self.corner_sources, load_warnings=self.load_warnings,
                     steering=self.steering)
        parts.update(changes)
        return assemble_model(**parts)

    def portable_sources(self) -> dict:
        """The model's files as a self-contained set, ``{name: text}``: ``model.yaml`` and, for an
        axle, its corner files as ``corners/<file>`` with the axle's ``file:`` fields pointing
        there. Written side by side (a run folder) or read back with ``model_from_text(...,
        corner_texts=...)`` (a recording), they make this model again, whatever the current
        directory holds. See :mod:`virtual_kc.model.sources`."""
        from .sources import portable_sources
        return portable_sources(self)

    def renamed(self, suffix: str = "", wheel_name: str | None = None) -> "SuspensionModel":
        """The same model with every name (hardpoint, element, bushing) given ``suffix``; a single
        wheel may be renamed ``wheel_name`` (how an axle file takes over a corner file)."""
        return self._transformed(suffix, wheel_name, mirror=False)

    def mirrored(self, suffix: str = "", wheel_name: str | None = None) -> "SuspensionModel":
        """The mirror image in the vehicle's XZ plane (Y -> -Y), every name given ``suffix``.

        Hardpoints change the sign of Y; each bushing frame R becomes M R M (M = diag(1, -1, 1),
        X1Z2Y3 angles (a, b, c) -> (-a, b, -c)), so its local y, rx and rz deflections change
        sign, and its y, rx and rz characteristics g become -g(-u) (the same for a symmetric
        curve): the mirror image deflects and pushes back exactly as the original does. A wheel's
        side flips. The rack axis is kept: one rack moves along the same vehicle-frame axis on
        both sides (rack travel +r in the mirror image is the mirror of -r in the original).
        """
        return self._transformed(suffix, wheel_name, mirror=True)

    def _transformed(self, suffix: str, wheel_name, mirror: bool) -> "SuspensionModel":
        from .curves import mirrored_curve
        M = np.diag([1.0, -1.0, 1.0]) if mirror else np.eye(3)
        sy = -1.0 if mirror else 1.0
        n = (lambda s: s + suffix) if suffix else (lambda s: s)
        keep = (GROUND, RACK)
        el = lambda s: s if s in keep else n(s)  # noqa: E731
        hp = {n(k): v * np.array([1.0, sy, 1.0]) for k, v in self.hardpoints.items()}
        def inertia(mp):  # the mirror image's centre of mass and inertia tensor (M I M)
            if mp is None or not mirror:
                return mp
            return replace(mp, centre_of_mass_mm=np.asarray(mp.centre_of_mass_mm) * np.array([1.0, -1.0, 1.0]),
                           inertia_kgmm2=M @ np.asarray(mp.inertia_kgmm2) @ M)
        ents = tuple(Entity(n(e.name), e.kind, n(e.reference), tuple(n(p) for p in e.points), inertia(e.inertia))
                     for e in self.entities)
        bus = []
        for b in self.bushings:
            if mirror:
                ang = tuple(float(a) + 0.0 for a in (-b.orientation_deg[0], b.orientation_deg[1], -b.orientation_deg[2]))
                curves = tuple(mirrored_curve(c) if d in ("y", "rx", "rz") else c
                               for c, d in zip(b.curves, DIRECTIONS))
                bus.append(Bushing(n(b.name), el(b.side_a), el(b.side_b), n(b.at), frozen_array(b.position_mm @ M), ang,
                                   frozen_array(M @ b.orientation @ M), curves, b.group, b.friction))  # Jenkins: odd
            else:
                bus.append(replace(b, name=n(b.name), side_a=el(b.side_a), side_b=el(b.side_b), at=n(b.at)))
        rods = tuple(replace(r, name=n(r.name), ends=tuple(n(e) for e in r.ends),
                             end_bushings=tuple(n(e) for e in r.end_bushings)) for r in self.spring_rods)
        wheels = tuple(replace(w, carrier=n(w.carrier), centre=n(w.centre), contact_patch=n(w.contact_patch),
                               steering_axis=tuple(n(p) for p in w.steering_axis),
                               spin_axis=(w.spin_axis if w.spin_axis is None or not mirror
                                          else tuple(float(v) * m for v, m in zip(w.spin_axis, (1.0, -1.0, 1.0)))),
                               spin_axis_point=n(w.spin_axis_point) if w.spin_axis_point else "",
                               side=("right" if w.side == "left" else "left") if mirror else w.side,
                               name=(wheel_name if wheel_name and len(self.wheels) == 1 else w.name))
                       for w in self.wheels)
        order = (lambda t: tuple(n(x) for x in reversed(t))) if mirror else (lambda t: tuple(n(x) for x in t))
        bars = tuple(replace(a, name=n(a.name), arms=order(a.arms), pivot_bushings=order(a.pivot_bushings),
                             torsion_bushing=n(a.torsion_bushing), drop_links=order(a.drop_links),
                             attach_to=order(a.attach_to), axis=frozen_array(-(M @ a.axis)) if mirror else a.axis)
                     for a in self.anti_roll_bars)
        beams = tuple(bm.renamed(n, el, mirror) for bm in self.beams)
        wname = {w.name: w2.name for w, w2 in zip(self.wheels, wheels)}
        ew = {el(k): wname.get(v, v) for k, v in self.element_wheel.items()}
        st = self.steering
        if st is not None:  # its names follow; a mirror image keeps the rack axis, so the gear's frame
            st = replace(st, housing=n(st.housing), rack=n(st.rack), gear_bushing=n(st.gear_bushing),
                         mount_bushings=tuple(n(x) for x in st.mount_bushings))
        return self._rebuild(hardpoints=hp, entities=ents, bushings=tuple(bus), spring_rods=rods, wheels=wheels,
                             side=wheels[0].side, anti_roll_bars=bars, beams=beams, element_wheel=ew, steering=st)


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
    # (nBu, 6) per bushing direction, the deflection's prescribed offset per mm of rack travel
    # (q -= rack_mm * shift): the steering gear's axial direction, 0 elsewhere and on a model
    # without a steering system (then has_shift is False and the solver skips it)
    bushing_shift: np.ndarray
    has_shift: bool
    equation_labels: tuple
    unknown_labels: tuple
    max_rate: float  # stiffest translational rate in the model, N/mm
    size_mm: float  # largest hardpoint distance from the origin, mm


def assemble_model(name, description, file, text, side, hardpoints, entities, bushings, spring_rods, wheels, rack_axis,
              anti_roll_bars=(), element_wheel=None, vehicle=None, reuse: "Layout | None" = None,
              corner_sources=(), load_warnings=(), beams=(), steering=None):
    """The frozen model and its solver layout. ``reuse``: the layout of a model with the same
    entities, bushings and rods in the same order, whose curve banks (and stiffest rate) are taken
    over where the curves are the same objects (a hardpoint perturbation rebuilds no curve bank)."""
    if isinstance(wheels, WheelDeclaration):
        wheels = (wheels,)
    wheels = tuple(wheels)
    hardpoints = {k: v if isinstance(v, np.ndarray) and not v.flags.writeable else frozen_array(v)
                  for k, v in hardpoints.items()}
    wheels = tuple(spin_axis_of_points(w, hardpoints) for w in wheels)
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
    shift = np.zeros((nBu, 6))
    if steering is not None:
        shift[bidx[steering.gear_bushing], steering.axial_direction] = steering.axial_sign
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
        ref_mm=frozen_array(ref), side_entity=side_entity, side_ua=side_ua, side_inv_len=frozen_array(side_inv_len),
        bushing_pos_mm=frozen_array(pos), bushing_rel_mm=frozen_array(rel), bushing_R=frozen_array(Rb),
        bushing_curves=bank,
        rod_axial=rod_bank,
        rod_preload_N=frozen_array([s.preload_N for s in spring_rods]),
        rod_entity=rod_entity, rod_end2_bushing=rod_end2_bushing, rod_end2_sign=frozen_array(rod_end2_sign),
        rod_axis_rel_mm=frozen_array(rod_axis), incidence=frozen_array(incidence),
        bushing_shift=frozen_array(shift), has_shift=steering is not None,
        equation_labels=tuple(eq_labels), unknown_labels=tuple(un_labels),
        max_rate=float(max_rate), size_mm=max(size, 1.0))
    for arr in (side_entity, side_ua, rod_entity, rod_end2_bushing):
        arr.setflags(write=False)
    return SuspensionModel(name, description, file, text, side, MappingProxyType(hardpoints), entities, bushings,
                           spring_rods, wheels[0], frozen_array(rack_axis), layout, wheels=wheels,
                           anti_roll_bars=tuple(anti_roll_bars), beams=tuple(beams),
                           element_wheel=MappingProxyType(dict(element_wheel or {})),
                           vehicle=vehicle, corner_sources=tuple(corner_sources),
                           load_warnings=tuple(load_warnings), steering=steering)
