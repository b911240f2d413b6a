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
from functools import cached_property
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import ConfigError
from .friction import parse_bushing_friction, parse_rod_friction
from .inertia import MassProperties, parse_end_masses, parse_inertia
from .curves import (BALL_JOINT_ROTATION_Nmm_per_deg, RIGID_ROTATION_Nmm_per_deg, RIGID_TRANSLATION_N_per_mm,
                     CurveBank, Curve, add_curves, linear_curve, parse_curve, stop_curve)
from .rotations import angles_from_matrix, matrix_from_angles_deg
from .vehicle import parse_vehicle
from .wheel_axes import frame_angles, spin_axis_from_angles, static_angles_deg, wheel_frame
from .yamlio import Field, _type_name, did_you_mean, document_line, load_yaml, parse_yaml_text

GROUND = "chassis"
METRES_LIMIT_mm = 10.0  # every hardpoint of a file within this of the origin: the file is in metres
JOINT_RATE_N_per_mm = 5.0e4  # a bushing at least this stiff in translation is a joint, not rubber
ROTATIONAL_RATIO_mm2_per_deg = 0.04  # rubber's stiffest rotational rate (N*mm/deg) per N/mm, at least
JOINT_DISTANCE_mm = 300.0  # a joint this far from every other point of its body is suspicious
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
    inertia: object = None  # MassProperties (model/inertia.py) or None: massless (only modal analysis uses it)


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
    friction: tuple = ()  # JenkinsFriction elements (virtual_kc.model.friction), by direction; () = none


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
    friction: object = None  # axial JenkinsFriction (virtual_kc.model.friction) or None


@dataclass(frozen=True)
class WheelDeclaration:
    """One wheel of the model. A single-corner file declares one (``wheel:`` and the top-level
    ``side:``); an axle one per corner, named after the corner."""

    carrier: str  # the body whose attitude gives camber, toe and side view angle
    centre: str  # hardpoint of the wheel centre WC
    contact_patch: str  # hardpoint of the contact patch
    radius_mm: float
    width_mm: float
    name: str = "wheel"  # the wheel's name (an axle's corner name, e.g. front_left)
    side: str = "left"  # "left" (outward is +Y) or "right"
    # Two hardpoints (upper, lower) on the steering (kingpin) axis, each carried by the wheel carrier
    # or by an element bushed to it (a MacPherson's strut top mount); () = none declared, the metrics
    # then use the carrier's instantaneous screw axis under steering (virtual_kc.analysis.metrics).
    steering_axis: tuple = ()
    # The design direction of the spin axis, an outward unit vector in the vehicle frame, carried
    # by the carrier (``wheel.static_camber_deg`` / ``static_toe_deg`` or ``wheel.spin_axis``);
    # None = not declared: the carrier's design Y axis, as in the paper (virtual_kc.model.wheel_axes).
    spin_axis: tuple | None = None
    spin_axis_point: str = ""  # the hardpoint ``wheel.spin_axis`` named, "" when given by angles

    @property
    def side_sign(self) -> int:
        """+1 for a left wheel (outward is +Y), -1 for a right wheel."""
        return 1 if self.side == "left" else -1

    @property
    def has_spin_axis(self) -> bool:
        """True when the wheel declares its spin axis (then its angle channels follow that axis)."""
        return self.spin_axis is not None

    @cached_property
    def design_frame(self) -> np.ndarray:
        """The wheel frame ``W0 = [heading, spin axis (to +Y), up]`` at design (columns, vehicle
        frame; the identity without a declared axis): :func:`~.wheel_axes.wheel_frame`."""
        if self.spin_axis is None:
            return np.eye(3)
        return wheel_frame(self.spin_axis, self.side_sign)

    @cached_property
    def static_angles_deg(self) -> tuple:
        """(static camber, static toe) in deg, ISO 8855 signs: camber positive top outward
        (negative top inward), toe positive toe-in; (0, 0) without a declared axis."""
        if self.spin_axis is None:
            return 0.0, 0.0
        phi, _, psi = frame_angles(self.design_frame)  # as the channels read them: zero change at design
        return -self.side_sign * math.degrees(phi), -self.side_sign * math.degrees(psi)


@dataclass(frozen=True, eq=False)
class AntiRollBar:
    """An anti-roll bar, expanded by the loader into ordinary elements (see ``anti_roll_bars``).

    Two half-bar bodies (``arms``: the left one first) turn on ``pivot_bushings`` (rigid in
    translation, free in rotation) and are joined at the bar centre by ``torsion_bushing``, whose
    local x axis is the bar axis: rigid in every direction but the twist, which carries the bar's
    torsional characteristic. The ``drop_links`` are spring rods from each arm end to a body of
    each corner. Twist is the torsion bushing's rx deflection (deg), the right half relative to
    the left about ``axis`` (a unit vector along the line through the pivots, towards +Y for a bar
    across the car). The torsion bushing's local frame is the vehicle frame turned by the least
    rotation that lays its nearest axis (y for a bar across the car) on the bar axis.
    """

    name: str
    arms: tuple  # (left half-bar body, right half-bar body)
    pivot_bushings: tuple  # (left, right)
    torsion_bushing: str
    drop_links: tuple  # (left spring rod, right spring rod)
    attach_to: tuple  # (body of the left drop link's lower end, body of the right one's)
    axis: np.ndarray  # unit bar axis in the vehicle frame (the torsion bushing's twist axis)
    rate_Nmm_per_deg: float  # torsional rate at zero twist
    twist_direction: int = 4  # index (3 rx, 4 ry, 5 rz) of the twist in the torsion bushing's deflection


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
    # element name (body, spring rod, bushing) -> the wheel (corner) it belongs to, "" for none
    element_wheel: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), repr=False)
    vehicle: object = None  # VehicleData of the optional ``vehicle:`` block (virtual_kc.model.vehicle), or None
    # an axle file's corner files as read (virtual_kc.model.sources.CornerSource), so that a run
    # folder or a recording holds everything the model was made of (see portable_sources)
    corner_sources: tuple = field(default=(), repr=False)
    # what the loader found suspicious but not wrong (one line each, "file:line: field: found ...;
    # expected ..."), e.g. a rotational rate that looks like N*m/deg: a run lists them in its notes
    load_warnings: tuple = field(default=(), repr=False)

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
        return self._rebuild(hardpoints=hp, bushings=bus, spring_rods=rods, reuse=self.layout)

    def with_translational_scale(self, factor: float) -> "SuspensionModel":
        """A copy with every bushing's translational curves scaled (the rigid-link limit test)."""
        m = self
        for g in self.bushing_groups():
            m = m.with_bushing_scale(factor, g, "all", directions=("x", "y", "z"))
        return m

    def _rebuild(self, **changes) -> "SuspensionModel":
        """A copy with some of the parts replaced, index maps rebuilt (no YAML is read again)."""
        parts = dict(name=self.name, description=self.description, file=self.file, text=self.source_text,
                     side=self.side, hardpoints=dict(self.hardpoints), entities=self.entities,
                     bushings=self.bushings, spring_rods=self.spring_rods, wheels=self.wheels,
                     rack_axis=self.rack_axis, anti_roll_bars=self.anti_roll_bars,
                     element_wheel=dict(self.element_wheel), vehicle=self.vehicle,
                     corner_sources=self.corner_sources, load_warnings=self.load_warnings)
        parts.update(changes)
        return _assemble(**parts)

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
                bus.append(Bushing(n(b.name), el(b.side_a), el(b.side_b), n(b.at), _frozen(b.position_mm @ M), ang,
                                   _frozen(M @ b.orientation @ M), curves, b.group, b.friction))  # Jenkins: odd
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
                             attach_to=order(a.attach_to), axis=_frozen(-(M @ a.axis)) if mirror else a.axis)
                     for a in self.anti_roll_bars)
        wname = {w.name: w2.name for w, w2 in zip(self.wheels, wheels)}
        ew = {el(k): wname.get(v, v) for k, v in self.element_wheel.items()}
        return self._rebuild(hardpoints=hp, entities=ents, bushings=tuple(bus), spring_rods=rods, wheels=wheels,
                             side=wheels[0].side, anti_roll_bars=bars, element_wheel=ew)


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
            "bushings", "rack", "wheel", "wheels", "vehicle")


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


def model_from_text(text: str, file: str = "<text>", corner_texts: dict | None = None) -> SuspensionModel:
    """A model from YAML text. ``corner_texts`` ({file as written in ``corners:``: text}) supplies
    an axle's corner files, e.g. from a recording's attachments; others are read from disk."""
    return model_from_data(parse_yaml_text(text, file), file, text, corner_texts)


def model_from_data(data, file: str, text: str = "", corner_texts: dict | None = None) -> SuspensionModel:
    root = Field(data, file, document_line(data, text), "")
    if isinstance(data, dict) and "corners" in data:
        return _axle_from_data(root, file, text, corner_texts)
    root.mapping("a mapping with the fields " + ", ".join(TOP_KEYS))
    several = root.has("wheels")  # several wheels in one file, each with its side
    root.check_keys(TOP_KEYS, tuple(k for k in ("name", "units", "side", "hardpoints", "bushings", "wheel")
                                    if not (several and k in ("side", "wheel"))))
    name, description = _name_and_description(root)
    _check_units(root.get("units"))
    side = None if several else root.get("side").text("left or right", choices=("left", "right"))
    b = _Builder(root)
    b.add_hardpoints(root.get("hardpoints"), required=True)
    b.check_metres(root.get("hardpoints"), list(b.hardpoints))
    if root.has("bushing_types"):
        b.add_types(root.get("bushing_types"))
    b.add_bodies(root.get("bodies", {}))
    b.add_rods(root.get("spring_rods", {}))
    if not b.entity_names:
        raise root.error("no bodies and no spring rods", "at least one rigid body or spring rod")
    bushings_f = root.get("bushings").mapping("a mapping of bushing names")
    b.add_bushings(bushings_f)
    if not b.bushings:
        raise bushings_f.error("an empty mapping", "at least one bushing")
    if several:
        if root.has("wheel") or root.has("side"):
            raise root.get("wheels").error("wheels together with " + ("wheel" if root.has("wheel") else "side"),
                                           "either wheel and side (one corner) or wheels (each with its side)")
        wf = root.get("wheels").mapping("a mapping of wheel names to {carrier, centre, contact_patch, side, ...}")
        for wn, f in wf.items():
            b.add_wheel(f, str(wn), None)
        if not b.wheels:
            raise wf.error("an empty mapping", "at least one wheel")
    else:
        b.add_wheel(root.get("wheel"), "wheel", side)
    rack_axis = _rack_axis(root)
    return b.finish(name, description, file, text, rack_axis,
                    parse_vehicle(root.get("vehicle")) if root.has("vehicle") else None)


def _name_and_description(root: Field):
    name = root.get("name").text("a model name")
    description = root.get("description", "").value or ""
    if not isinstance(description, str):
        raise root.get("description").error(_type_name(description), "a description text")
    return name, description


def _rack_axis(root: Field):
    rack_axis = np.array([0.0, 1.0, 0.0])
    if root.has("rack"):
        rf = root.get("rack")
        rf.check_keys(("axis",))
        ax = np.array(rf.get("axis", [0, 1, 0]).vector(3, "a direction [x, y, z]"))
        norm = math.hypot(*ax)  # np.linalg.norm overflows to inf for 1e200 and the axis became zero
        if norm < 1e-9:
            raise rf.get("axis").error("a zero vector", "a non-zero direction")
        rack_axis = ax / norm
    return rack_axis


class _Builder:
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
        self.inertias = {}  # element name -> MassProperties (optional blocks; modal analysis uses them)
        self.bushing_fields = {}  # bushing name -> its Field (the warnings name it)
        self.warnings = []  # load-time warnings (virtual_kc.model.checks): one line each, as an error's

    def warn(self, fld: Field, found: str, expected: str):
        self.warnings.append(str(ConfigError(fld.file, fld.line, fld.path or "<top level>", found, expected)))

    # -- names -------------------------------------------------------------------------------------
    def point(self, fld: Field) -> str:
        n = fld.text("a hardpoint name")
        if n not in self.hardpoints:
            raise fld.error(f"the unknown hardpoint {n!r}", _names_hint("a hardpoint", self.hardpoints, n))
        return n

    def _new_hardpoint(self, fld: Field, name: str, xyz):
        if name in self.hardpoints:
            raise fld.error(f"the hardpoint name {name!r} again", "a hardpoint name not used by a corner")
        self.hardpoints[name] = _frozen(xyz)

    def _new_element(self, fld: Field, name: str, what: str):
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
                    self._new_hardpoint(m.get(hp_name), name, v)  # raises: the name again
                self.hardpoints[name] = _frozen(v)
                continue
            hp = m.get(hp_name)
            self._new_hardpoint(hp, str(hp_name), hp.vector(3, "[x, y, z] in mm, three finite numbers",
                                                           max_abs=MAX_COORD_mm))
        if required and not self.hardpoints:
            raise fld.error("an empty mapping", "at least one hardpoint")

    def add_types(self, fld: Field):
        for tn, tf in fld.mapping("a mapping of bushing type names").items():
            self.types[str(tn)] = _parse_stiffness(tf)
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

    def _curves_of(self, stiff_f: Field):
        if isinstance(stiff_f.value, str):
            tn = stiff_f.value
            if tn in ("rigid", "ball_joint"):
                return _shorthand(tn)
            if tn in self.types:
                return self.types[tn]
            raise stiff_f.error(f"the unknown bushing type {tn!r}",
                                _names_hint("a bushing type", ["rigid", "ball_joint"] + list(self.types), tn))
        return _parse_stiffness(stiff_f)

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
                    raise it.error(f"the unknown element {n!r}", _names_hint("an element", valid_sides, n))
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
                _reject_radians(of, ang)
            curves = self._curves_of(bf.get("stiffness"))
            default_group = "chassis" if sides[0] in (GROUND, RACK) else "wheel"
            group = bf.get("group", default_group).text("a group name")
            if not isinstance(bf.get("stiffness").value, str):
                self.check_rotational_rates(bf.get("stiffness"), curves, f"the bushing {bu_name!r}")
            self.bushing_fields[bu_name] = bf.get("at")
            friction = parse_bushing_friction(bf.get("friction")) if bf.has("friction") else ()
            self._add_bushing(Bushing(bu_name, sides[0], sides[1], at, _frozen(self.hardpoints[at]), ang,
                                      _frozen(matrix_from_angles_deg(ang)), tuple(curves), group, friction),
                              bf.get("at"))
            names.add(bu_name)

    def _add_bushing(self, b: Bushing, at_f: Field | None):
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
                "static_camber_deg", "static_toe_deg", "spin_axis")
        if side is None:
            wf.check_keys(keys + ("side",), ("carrier", "centre", "contact_patch", "side"))
            side = wf.get("side").text("left or right", choices=("left", "right"))
        else:
            wf.check_keys(keys, ("carrier", "centre", "contact_patch"))
        carrier = wf.get("carrier").text("the name of the wheel carrier body")
        if carrier not in self.body_specs:
            raise wf.get("carrier").error(f"the unknown body {carrier!r}", _names_hint("a rigid body", self.body_specs, carrier))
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
            _steering_axis(wf, carrier, self.body_specs, self.rod_specs, self.bushings, self.point, hp),
            *_spin_axis(wf, side, wc, self.point, hp)))

    # -- corners of an axle ----------------------------------------------------------------------
    def add_corner(self, corner: SuspensionModel, fld: Field):
        """Take over the elements of a loaded (validated, renamed, maybe mirrored) corner model."""
        for k, v in corner.hardpoints.items():
            self._new_hardpoint(fld, k, v)
        for e in corner.entities:
            self._new_element(fld, e.name, "corner element")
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
            self._add_bushing(b, None)
        self.wheels.extend(corner.wheels)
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
        _check_connected(entities, self.bushings, self.root)
        wheels = tuple(self.wheels)
        ew = dict(self.element_wheel)
        if len(wheels) == 1:
            ew = {n: wheels[0].name for n in [e.name for e in entities] + [b.name for b in self.bushings]}
        for n in [e.name for e in entities] + [b.name for b in self.bushings]:
            ew.setdefault(n, "")
        self._check_joint_distances(entities)
        model = _assemble(name, description, file, text, wheels[0].side, self.hardpoints, tuple(entities),
                          tuple(self.bushings), tuple(spring_rods), wheels, _frozen(rack_axis),
                          anti_roll_bars=tuple(self.bars), element_wheel=ew, vehicle=vehicle,
                          corner_sources=corner_sources, load_warnings=tuple(dict.fromkeys(self.warnings)))
        _check_not_a_mechanism(model, self.root)
        if not corner_sources:  # an axle's corners were checked as corner files
            near = _near_mechanism(model, self.root)
            if near:
                object.__setattr__(model, "load_warnings", tuple(dict.fromkeys(model.load_warnings + tuple(near))))
        return model


# ------------------------------------------------------------------------------------------------
# Axles: corners (one file each, maybe mirrored) plus what joins them
# ------------------------------------------------------------------------------------------------
AXLE_KEYS = ("name", "description", "units", "corners", "hardpoints", "bushing_types", "bodies", "spring_rods",
             "bushings", "rack", "anti_roll_bars", "vehicle")
CORNER_KEYS = ("file", "mirror", "suffix", "description")


def _axle_from_data(root: Field, file: str, text: str, corner_texts: dict | None = None) -> SuspensionModel:
    from .sources import CornerSource
    root.mapping("a mapping with the fields " + ", ".join(AXLE_KEYS))
    root.check_keys(AXLE_KEYS, ("name", "units", "corners"))
    name, description = _name_and_description(root)
    _check_units(root.get("units"))
    b = _Builder(root)
    cf = root.get("corners").mapping("a mapping of wheel names to {file, mirror, suffix}")
    first_axis = first_vehicle = None
    sources = []
    for wn, f in cf.items():
        wn = str(wn)
        if not wn.isidentifier():
            raise f.error(f"the wheel name {wn!r}", "an identifier (letters, digits, _), e.g. front_left")
        f.mapping("a corner: {file: a single-corner model file, mirror: true|false, suffix: text}")
        f.check_keys(CORNER_KEYS, ("file",))
        corner = _load_corner(f.get("file"), file, corner_texts)
        sources.append(CornerSource(wn, f.get("file").line, str(f.get("file").value), corner.file, corner.source_text))
        if corner.is_axle:
            raise f.get("file").error(f"the axle model {corner.name!r}", "a single-corner model file")
        mirror = f.get("mirror", False).boolean("true or false (the corner's mirror image, Y -> -Y)")
        suffix = f.get("suffix", "_" + wn).text("a suffix that makes the corner's names distinct, e.g. _L")
        if first_axis is None:
            first_axis, first_vehicle = corner.rack_axis, corner.vehicle
        corner = corner.mirrored(suffix, wn) if mirror else corner.renamed(suffix, wn)
        b.add_corner(corner, f)
    if not b.wheels:
        raise cf.error("an empty mapping", "at least one corner")
    if root.has("hardpoints"):
        before = set(b.hardpoints)
        b.add_hardpoints(root.get("hardpoints"))
        b.check_metres(root.get("hardpoints"), [n for n in b.hardpoints if n not in before])
    if root.has("bushing_types"):
        b.add_types(root.get("bushing_types"))
    b.add_bodies(root.get("bodies", {}))
    b.add_rods(root.get("spring_rods", {}))
    if root.has("anti_roll_bars"):
        for bn, bf in root.get("anti_roll_bars").mapping("a mapping of anti-roll bar names").items():
            _expand_anti_roll_bar(b, str(bn), bf)
    if root.has("bushings"):
        b.add_bushings(root.get("bushings").mapping("a mapping of bushing names"))
    rack_axis = _rack_axis(root) if root.has("rack") else first_axis
    vehicle = parse_vehicle(root.get("vehicle")) if root.has("vehicle") else first_vehicle
    return b.finish(name, description, file, text, rack_axis, vehicle, corner_sources=tuple(sources))


def _load_corner(fld: Field, axle_file: str, corner_texts: dict | None = None) -> SuspensionModel:
    from ..resources import bundled_names, resolve_resource
    rel = fld.text("a single-corner model file (a path relative to this file, or a bundled name)")
    if corner_texts is not None and rel in corner_texts:
        return model_from_text(corner_texts[rel], rel)
    cand = Path(axle_file).parent / rel if not axle_file.startswith("<") else Path(rel)
    try:
        p = cand if cand.is_file() else resolve_resource(rel, "config")
    except (FileNotFoundError, ValueError):
        raise fld.error(f"the model file {rel!r}, which does not exist",
                        "a model file path or a bundled model name (" + ", ".join(bundled_names("config")) + ")"
                        ) from None
    return load_model(p)


ARB_KEYS = ("pivots", "arm_ends", "drop_links", "rate_Nm_per_deg", "torsion", "pivot_stiffness",
            "drop_link_axial", "description")
DROP_LINK_KEYS = ("to", "body")


def _expand_anti_roll_bar(b: _Builder, name: str, fld: Field):
    """An anti-roll bar as the elements the model already has (see :class:`AntiRollBar`)."""
    fld.mapping("an anti-roll bar: {pivots, arm_ends, drop_links, rate_Nm_per_deg or torsion}")
    fld.check_keys(ARB_KEYS, ("pivots", "arm_ends", "drop_links"))

    def two(key, what):
        items = fld.get(key).list(f"two hardpoint names [left, right] of the {what}", min_len=2)
        if len(items) != 2:
            raise fld.get(key).error(f"a list of {len(items)} items", f"two hardpoint names [left, right] of the {what}")
        return [b.point(it) for it in items]

    pivots = two("pivots", "bar's pivot bearings on the chassis")
    arm_ends = two("arm_ends", "arm ends (the drop links' upper joints)")
    hp = b.hardpoints
    if not (hp[pivots[0]][1] > 0 > hp[pivots[1]][1]):
        raise fld.get("pivots").error(f"pivots at Y {hp[pivots[0]][1]:g} and {hp[pivots[1]][1]:g} mm",
                                      "the left pivot first (Y > 0), then the right one (Y < 0)")
    links = fld.get("drop_links").list("two drop links [{to, body}, {to, body}] (left, right)", min_len=2)
    if len(links) != 2:
        raise fld.get("drop_links").error(f"a list of {len(links)} items", "two drop links (left, right)")
    if fld.has("rate_Nm_per_deg") == fld.has("torsion"):
        raise fld.error("both or neither of rate_Nm_per_deg and torsion",
                        "exactly one: rate_Nm_per_deg (N*m/deg) or torsion (a curve in N*mm/deg)")
    if fld.has("rate_Nm_per_deg"):
        rate = fld.get("rate_Nm_per_deg").number("a torsional rate in N*m/deg (>= 0)", nonnegative=True,
                                                 max_abs=1e6)
        torsion = linear_curve(rate * 1000.0)
    else:
        torsion = parse_curve(fld.get("torsion"), "N*mm/deg")
    rigid_t = linear_curve(RIGID_TRANSLATION_N_per_mm)
    rigid_r = linear_curve(RIGID_ROTATION_Nmm_per_deg)
    free = linear_curve(0.0)
    pivot_curves = b._curves_of(fld.get("pivot_stiffness")) if fld.has("pivot_stiffness") else \
        (rigid_t, rigid_t, rigid_t, free, free, free)
    link_axial = parse_curve(fld.get("drop_link_axial"), "N/mm") if fld.has("drop_link_axial") else rigid_t
    axis = hp[pivots[0]] - hp[pivots[1]]
    axis = axis / np.linalg.norm(axis)
    R, kt = _frame_along(axis)
    if R[:, kt] @ axis < 0:
        axis = -axis
    ang = _angles_deg(R)
    centre = f"{name}_centre"
    b._new_hardpoint(fld, centre, 0.5 * (hp[pivots[0]] + hp[pivots[1]]))
    arms, pivot_bu, rods, bodies = [], [], [], []
    for k, side in enumerate(("left", "right")):
        lf = links[k]
        lf.mapping("a drop link: {to: its lower end (a hardpoint), body: the body it acts on}")
        lf.check_keys(DROP_LINK_KEYS, DROP_LINK_KEYS)
        low = b.point(lf.get("to"))
        body = lf.get("body").text("the body the drop link acts on (e.g. a corner's lower arm)")
        if body not in b.entity_names:
            raise lf.get("body").error(f"the unknown element {body!r}", _names_hint("an element", b.entity_names, body))
        arm = f"{name}_arm_{side}"
        link = f"{name}_link_{side}"
        for n in (arm, link):
            b._new_element(fld, n, "anti-roll bar element")
        b.body_specs[arm] = ([pivots[k], arm_ends[k], centre], pivots[k], fld)
        b.entity_names.append(arm)
        L = float(np.linalg.norm(hp[low] - hp[arm_ends[k]]))
        if L < 1.0:
            raise lf.get("to").error(f"a drop link of length {L:.3g} mm", "a lower end at least 1 mm from the arm end")
        b.rod_specs[link] = ([arm_ends[k], low], L, link_axial, 0.0, "link", fld)
        b.entity_names.append(link)
        pv = f"{name}_pivot_{side}"
        b._add_bushing(Bushing(pv, GROUND, arm, pivots[k], _frozen(hp[pivots[k]]), ang, _frozen(R),
                               pivot_curves, "anti_roll_bar"), fld)
        # drop-link joints: spherical, the link's spin held at the arm end only, so that a bar of
        # zero rate puts exactly nothing into the corner
        RL, ks = _frame_along(hp[low] - hp[arm_ends[k]])
        la = _angles_deg(RL)
        spin = [free, free, free]
        spin[ks] = linear_curve(BALL_JOINT_ROTATION_Nmm_per_deg)
        b._add_bushing(Bushing(f"{link}_top", arm, link, arm_ends[k], _frozen(hp[arm_ends[k]]), la, _frozen(RL),
                               (rigid_t, rigid_t, rigid_t, *spin), "anti_roll_bar"), fld)
        b._add_bushing(Bushing(f"{link}_bottom", link, body, low, _frozen(hp[low]), la, _frozen(RL),
                               (rigid_t, rigid_t, rigid_t, free, free, free), "anti_roll_bar"), fld)
        b.bushing_fields[f"{link}_bottom"] = lf.get("body")
        arms.append(arm)
        pivot_bu.append(pv)
        rods.append(link)
        bodies.append(body)
    tb = f"{name}_torsion"
    rot = [rigid_r, rigid_r, rigid_r]
    rot[kt] = torsion
    b._add_bushing(Bushing(tb, arms[0], arms[1], centre, _frozen(hp[centre]), ang, _frozen(R),
                           (rigid_t, rigid_t, rigid_t, *rot), "anti_roll_bar"), fld)
    b.bars.append(AntiRollBar(name, tuple(arms), tuple(pivot_bu), tb, tuple(rods), tuple(bodies), _frozen(axis),
                              float(torsion.slope_at_zero()), 3 + kt))


def _frame_along(axis) -> tuple:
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


def _angles_deg(R) -> tuple:
    return tuple(float(a) + 0.0 for a in np.rad2deg(angles_from_matrix(R)))


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _names_hint(what, names, name=None) -> str:
    """``a hardpoint defined in the file (A, B, ...)`` and, for a misspelt ``name``, the nearest
    of them: `` (did you mean 'B'?)``."""
    names = sorted(str(n) for n in names)
    shown = ", ".join(names[:12]) + (" ..." if len(names) > 12 else "")
    return f"{what} defined in the file ({shown})" + (did_you_mean(name, names) if name is not None else "")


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


def _steering_axis(wf: Field, carrier, body_specs, rod_specs, bushings, point, hardpoints) -> tuple:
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


def _spin_axis(wf: Field, side: str, centre: str, point, hardpoints) -> tuple:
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


def _spin_axis_of_points(w: WheelDeclaration, hardpoints) -> WheelDeclaration:
    """A wheel whose spin axis a hardpoint gives, with the axis taken from the current hardpoints
    (a study that moves that point or the wheel centre turns the axis with them)."""
    if not w.spin_axis_point:
        return w
    d = np.asarray(hardpoints[w.spin_axis_point], float) - np.asarray(hardpoints[w.centre], float)
    a = tuple(float(v) + 0.0 for v in d / np.linalg.norm(d))
    return w if a == w.spin_axis else replace(w, spin_axis=a)


def _bushings_field(root: Field) -> Field:
    return root.get("bushings") if root.has("bushings") else root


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
        raise _bushings_field(root).error(f"no elastic path to the chassis from {', '.join(floating)}",
                                         "every body and spring rod connected to the chassis through bushings")


def _check_not_a_mechanism(model: SuspensionModel, root: Field):
    from ..solver.residual import tangent_stiffness
    J = tangent_stiffness(model)
    try:
        if not np.all(np.isfinite(J)):
            raise np.linalg.LinAlgError
        s = np.linalg.svd(J, compute_uv=False)
    except np.linalg.LinAlgError:  # an overflowing characteristic; the SVD below would fail too
        raise _bushings_field(root).error("a stiffness matrix with non-finite entries at the design position",
                                         "characteristics with finite forces and rates") from None
    if not np.all(np.isfinite(s)) or s[-1] <= 1e-13 * s[0]:
        _, _, vt = np.linalg.svd(J)
        v = vt[-1]
        lab = model.layout.unknown_labels
        top = [lab[i] for i in np.argsort(-np.abs(v))[:3]]
        raise _bushings_field(root).error(
            f"a mechanism: the stiffness matrix is singular at the design position (free motion in {', '.join(top)})",
            "bushings that restrain every body and spring rod in all six directions")


NEAR_MECHANISM_N_per_mm = 3.0  # a contact patch softer than this in some direction at design: a joint missing?


def _near_mechanism(model: SuspensionModel, root: Field) -> list:
    """Warnings for a near-mechanism at the design position: a wheel's contact patch that yields
    less than :data:`NEAR_MECHANISM_N_per_mm` in its softest direction (the largest eigenvalue
    of its 3x3 translational compliance from the tangent stiffness, no load, no preload), named by
    the motion it makes (the unknowns with the largest share, rotations weighted by 100 mm). The
    bundled models' softest is 32 N/mm (the paper's double wishbone, vertically: its spring); the
    paper's corner without its lower ball joint yields 0.076 N/mm (laterally: the upright rolls)."""
    from ..solver.residual import tangent_stiffness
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
            out.append(str(_bushings_field(root).error(
                f"a near-mechanism at the design position: the contact patch {w.contact_patch!r}{wheel} yields "
                f"{1.0 / lam[-1]:.3g} N/mm along [{u[0]:.2f}, {u[1]:.2f}, {u[2]:.2f}] (mostly {', '.join(top)})",
                "a joint that restrains that motion: is one missing?")))
    except (np.linalg.LinAlgError, ValueError):
        return out
    return out


def _assemble(name, description, file, text, side, hardpoints, entities, bushings, spring_rods, wheels, rack_axis,
              anti_roll_bars=(), element_wheel=None, vehicle=None, reuse: "Layout | None" = None,
              corner_sources=(), load_warnings=()):
    """The frozen model and its solver layout. ``reuse``: the layout of a model with the same
    entities, bushings and rods in the same order, whose curve banks (and stiffest rate) are taken
    over where the curves are the same objects (a hardpoint perturbation rebuilds no curve bank)."""
    if isinstance(wheels, WheelDeclaration):
        wheels = (wheels,)
    wheels = tuple(wheels)
    hardpoints = {k: v if isinstance(v, np.ndarray) and not v.flags.writeable else _frozen(v)
                  for k, v in hardpoints.items()}
    wheels = tuple(_spin_axis_of_points(w, hardpoints) for w in wheels)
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
                           spring_rods, wheels[0], _frozen(rack_axis), layout, wheels=wheels,
                           anti_roll_bars=tuple(anti_roll_bars), element_wheel=MappingProxyType(dict(element_wheel or {})),
                           vehicle=vehicle, corner_sources=tuple(corner_sources),
                           load_warnings=tuple(load_warnings))
