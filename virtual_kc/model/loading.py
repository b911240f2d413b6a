"""Loading a model: a file, a text or parsed YAML into a validated :class:`~virtual_kc.model.model.SuspensionModel`; an axle's corners (mirrored, suffixed) and anti-roll bars expanded into its bodies and bushings."""
from __future__ import annotations

import math
from pathlib import Path
import numpy as np
from ..errors import ConfigError
from .curves import BALL_JOINT_ROTATION_Nmm_per_deg, RIGID_ROTATION_Nmm_per_deg, RIGID_TRANSLATION_N_per_mm, linear_curve, parse_curve
from .alignment import aligned_text
from .vehicle import parse_vehicle
from .yamlio import Field, type_name, document_line, load_yaml, parse_yaml_text
from .beam_config import add_beams
from .builder import ModelBuilder, frame_along, names_hint
from .checks import check_units
from .elements import AntiRollBar, Bushing, GROUND
from .model import SuspensionModel, frozen_array
from .rotations import angles_deg
from .steering import expand_steering


# ------------------------------------------------------------------------------------------------
# Loading
# ------------------------------------------------------------------------------------------------
TOP_KEYS = ("name", "description", "units", "side", "hardpoints", "bushing_types", "bodies", "spring_rods",
            "bushings", "rack", "wheel", "wheels", "vehicle", "alignment", "beams", "steering")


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


def model_from_data(data, file: str, text: str = "", corner_texts: dict | None = None,
                    align: bool = True) -> SuspensionModel:
    root = Field(data, file, document_line(data, text), "")
    if isinstance(data, dict) and "corners" in data:
        return axle_from_data(root, file, text, corner_texts)
    root.mapping("a mapping with the fields " + ", ".join(TOP_KEYS))
    several = root.has("wheels")  # several wheels in one file, each with its side
    root.check_keys(TOP_KEYS, tuple(k for k in ("name", "units", "side", "hardpoints", "bushings", "wheel")
                                    if not (several and k in ("side", "wheel"))
                                    and not (k == "bushings" and root.has("beams"))))
    name, description = name_and_description(root)
    check_units(root.get("units"))
    side = None if several else root.get("side").text("left or right", choices=("left", "right"))
    b = ModelBuilder(root)
    b.add_hardpoints(root.get("hardpoints"), required=True)
    b.check_metres(root.get("hardpoints"), list(b.hardpoints))
    if root.has("bushing_types"):
        b.add_types(root.get("bushing_types"))
    b.add_bodies(root.get("bodies", {}))
    b.add_rods(root.get("spring_rods", {}))
    if not b.entity_names:
        raise root.error("no bodies and no spring rods", "at least one rigid body or spring rod")
    bushings_f = root.get("bushings", {}).mapping("a mapping of bushing names")
    b.add_bushings(bushings_f)
    if root.has("beams"):  # beams (virtual_kc.model.beams): node bodies and segment bushings
        add_beams(b, root.get("beams"))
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
    rack_axis = parse_rack_axis(root)
    if root.has("steering"):
        if not several:
            raise root.get("steering").error("a steering system in a single-corner file",
                                             "steering: in an axle file (corners:) or a file with wheels: (one rack "
                                             "for the axle's wheels)")
        expand_steering(b, root.get("steering"), rack_axis)
    model = b.finish(name, description, file, text, rack_axis,
                     parse_vehicle(root.get("vehicle")) if root.has("vehicle") else None)
    if align and root.has("alignment"):  # virtual_kc.model.alignment: adjust, then build the adjusted text
        if several:
            raise root.get("alignment").error("alignment in a file with wheels:",
                                              "alignment in a single-corner file (an axle aligns through its corners)")
        text = aligned_text(model, root.get("alignment"), text, file)
        model = model_from_data(parse_yaml_text(text, file), file, text, corner_texts, align=False)
    return model


def name_and_description(root: Field):
    name = root.get("name").text("a model name")
    description = root.get("description", "").value or ""
    if not isinstance(description, str):
        raise root.get("description").error(type_name(description), "a description text")
    return name, description


def parse_rack_axis(root: Field):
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


# ------------------------------------------------------------------------------------------------
# Axles: corners (one file each, maybe mirrored) plus what joins them
# ------------------------------------------------------------------------------------------------
AXLE_KEYS = ("name", "description", "units", "corners", "hardpoints", "bushing_types", "bodies", "spring_rods",
             "bushings", "rack", "anti_roll_bars", "vehicle", "beams", "steering")


CORNER_KEYS = ("file", "mirror", "suffix", "description")


def axle_from_data(root: Field, file: str, text: str, corner_texts: dict | None = None) -> SuspensionModel:
    from .sources import CornerSource
    root.mapping("a mapping with the fields " + ", ".join(AXLE_KEYS))
    root.check_keys(AXLE_KEYS, ("name", "units", "corners"))
    name, description = name_and_description(root)
    check_units(root.get("units"))
    b = ModelBuilder(root)
    cf = root.get("corners").mapping("a mapping of wheel names to {file, mirror, suffix}")
    first_axis = first_vehicle = None
    sources = []
    for wn, f in cf.items():
        wn = str(wn)
        if not wn.isidentifier():
            raise f.error(f"the wheel name {wn!r}", "an identifier (letters, digits, _), e.g. front_left")
        f.mapping("a corner: {file: a single-corner model file, mirror: true|false, suffix: text}")
        f.check_keys(CORNER_KEYS, ("file",))
        corner = load_corner(f.get("file"), file, corner_texts)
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
            expand_anti_roll_bar(b, str(bn), bf)
    if root.has("bushings"):
        b.add_bushings(root.get("bushings").mapping("a mapping of bushing names"))
    if root.has("beams"):
        add_beams(b, root.get("beams"))
    rack_axis = parse_rack_axis(root) if root.has("rack") else first_axis
    if root.has("steering"):
        expand_steering(b, root.get("steering"), rack_axis)
    vehicle = parse_vehicle(root.get("vehicle")) if root.has("vehicle") else first_vehicle
    return b.finish(name, description, file, text, rack_axis, vehicle, corner_sources=tuple(sources))


def load_corner(fld: Field, axle_file: str, corner_texts: dict | None = None) -> SuspensionModel:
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


def expand_anti_roll_bar(b: ModelBuilder, name: str, fld: Field):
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
    pivot_curves = b.curves_of(fld.get("pivot_stiffness")) if fld.has("pivot_stiffness") else \
        (rigid_t, rigid_t, rigid_t, free, free, free)
    link_axial = parse_curve(fld.get("drop_link_axial"), "N/mm") if fld.has("drop_link_axial") else rigid_t
    axis = hp[pivots[0]] - hp[pivots[1]]
    axis = axis / np.linalg.norm(axis)
    R, kt = frame_along(axis)
    if R[:, kt] @ axis < 0:
        axis = -axis
    ang = angles_deg(R)
    centre = f"{name}_centre"
    b.new_hardpoint(fld, centre, 0.5 * (hp[pivots[0]] + hp[pivots[1]]))
    arms, pivot_bu, rods, bodies = [], [], [], []
    for k, side in enumerate(("left", "right")):
        lf = links[k]
        lf.mapping("a drop link: {to: its lower end (a hardpoint), body: the body it acts on}")
        lf.check_keys(DROP_LINK_KEYS, DROP_LINK_KEYS)
        low = b.point(lf.get("to"))
        body = lf.get("body").text("the body the drop link acts on (e.g. a corner's lower arm)")
        if body not in b.entity_names:
            raise lf.get("body").error(f"the unknown element {body!r}", names_hint("an element", b.entity_names, body))
        arm = f"{name}_arm_{side}"
        link = f"{name}_link_{side}"
        for n in (arm, link):
            b.new_element(fld, n, "anti-roll bar element")
        b.body_specs[arm] = ([pivots[k], arm_ends[k], centre], pivots[k], fld)
        b.entity_names.append(arm)
        L = float(np.linalg.norm(hp[low] - hp[arm_ends[k]]))
        if L < 1.0:
            raise lf.get("to").error(f"a drop link of length {L:.3g} mm", "a lower end at least 1 mm from the arm end")
        b.rod_specs[link] = ([arm_ends[k], low], L, link_axial, 0.0, "link", fld)
        b.entity_names.append(link)
        pv = f"{name}_pivot_{side}"
        b.add_bushing(Bushing(pv, GROUND, arm, pivots[k], frozen_array(hp[pivots[k]]), ang, frozen_array(R),
                               pivot_curves, "anti_roll_bar"), fld)
        # drop-link joints: spherical, the link's spin held at the arm end only, so that a bar of
        # zero rate puts exactly nothing into the corner
        RL, ks = frame_along(hp[low] - hp[arm_ends[k]])
        la = angles_deg(RL)
        spin = [free, free, free]
        spin[ks] = linear_curve(BALL_JOINT_ROTATION_Nmm_per_deg)
        b.add_bushing(Bushing(f"{link}_top", arm, link, arm_ends[k], frozen_array(hp[arm_ends[k]]), la, frozen_array(RL),
                               (rigid_t, rigid_t, rigid_t, *spin), "anti_roll_bar"), fld)
        b.add_bushing(Bushing(f"{link}_bottom", link, body, low, frozen_array(hp[low]), la, frozen_array(RL),
                               (rigid_t, rigid_t, rigid_t, free, free, free), "anti_roll_bar"), fld)
        b.bushing_fields[f"{link}_bottom"] = lf.get("body")
        arms.append(arm)
        pivot_bu.append(pv)
        rods.append(link)
        bodies.append(body)
    tb = f"{name}_torsion"
    rot = [rigid_r, rigid_r, rigid_r]
    rot[kt] = torsion
    b.add_bushing(Bushing(tb, arms[0], arms[1], centre, frozen_array(hp[centre]), ang, frozen_array(R),
                           (rigid_t, rigid_t, rigid_t, *rot), "anti_roll_bar"), fld)
    b.bars.append(AntiRollBar(name, tuple(arms), tuple(pivot_bu), tb, tuple(rods), tuple(bodies), frozen_array(axis),
                              float(torsion.slope_at_zero()), 3 + kt))
