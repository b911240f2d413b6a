"""``alignment:``: set a wheel's static toe and camber at load time, as a car is aligned.

    alignment: {toe_deg: 0.10, camber_deg: -1.20}          # a single-corner file
    alignment: {toe_deg: 0.10, camber_deg: -1.20, camber_shim: {joint: UAW, direction: [0, 1, 0]}}
    alignment: {front_left: {toe_deg: 0.1}, ...}           # a file with ``wheels:``, per wheel name

The targets are the ISO 8855 angles of the wheel's declared spin axis at the design position
(``toe_deg`` positive toe-in, ``camber_deg`` positive top outward: the ``toe_deg`` and
``camber_deg`` channels, docs/model_format.md "The wheel's spin axis"); a spin axis must be
declared. The model is adjusted before anything runs, by turning the wheel carrier's geometry
(every hardpoint of the carrier body, and with it its spin axis) as the adjusters of a real car do:

- **toe, by the trackrod's length**: the carrier turns about its steering axis
  (``wheel.steering_axis``: the two ball joints, so neither arm moves) until the toe is the target.
  The trackrod's outer point goes with the carrier's steering arm: it moves (to first order along
  the trackrod) and the trackrod's length changes by what a trackrod adjuster would set.
- **camber, by a shim at a joint** (``camber_shim``: ``joint``, a hardpoint of the carrier, default
  the upper point of the steering axis; ``direction``, default outward along Y): the carrier turns
  about the other steering-axis point (the pivot P), about the axis normal to the joint's lever
  (J - P) and the direction, so that the joint moves along the direction (to first order; exactly
  on its circle about P). The body on the other side of that joint keeps it as its own point, so
  its outer point moves by the shim.

Toe and camber steps alternate until both are on target (within 1e-12 deg). No bushing is
deflected by the adjustment: the adjusted hardpoints are the new design geometry (bushing frames
keep their orientation). The adjusted file text (each moved hardpoint rewritten, with its value
before alignment in a comment; static angles the targets) is the model's ``source_text``: the run
folder's ``model.yaml``. The block stays in it: aligning an aligned model changes nothing.
"""
from __future__ import annotations

import math
import re

import numpy as np

from .wheel_axes import static_angles_deg

KEYS = ("toe_deg", "camber_deg", "camber_shim")
TOL_DEG = 1e-12
MAX_ANGLE_DEG = 10.0  # largest adjustment accepted


def parse_alignment(fld, wheel_names) -> dict:
    """``{wheel name: {"toe_deg", "camber_deg", "joint", "direction", "field"}}`` of an ``alignment:``
    field; a single-corner block (``toe_deg`` ... at its top) is the first wheel's."""
    fld.mapping("a mapping: {toe_deg, camber_deg, camber_shim} (or per wheel name)")
    if len(wheel_names) == 1 and not (set(fld.value) & set(wheel_names)):
        items = [(wheel_names[0], fld)]
    else:
        fld.check_keys(tuple(wheel_names))
        items = list(fld.items())
    out = {}
    for name, f in items:
        f.mapping("a mapping: {toe_deg, camber_deg, camber_shim}")
        f.check_keys(KEYS)
        if not (f.has("toe_deg") or f.has("camber_deg")):
            raise f.error("an alignment with neither toe_deg nor camber_deg", "toe_deg, camber_deg or both (deg)")
        e = {"field": f, "toe_deg": None, "camber_deg": None, "joint": None, "direction": None}
        if f.has("toe_deg"):
            e["toe_deg"] = f.get("toe_deg").number("a toe target in deg (ISO 8855: positive toe-in)", max_abs=10)
        if f.has("camber_deg"):
            e["camber_deg"] = f.get("camber_deg").number("a camber target in deg (ISO 8855: negative top inward)",
                                                         max_abs=10)
        if f.has("camber_shim"):
            sf = f.get("camber_shim")
            sf.mapping("a camber shim: {joint: HARDPOINT, direction: [x, y, z]}")
            sf.check_keys(("joint", "direction"))
            if sf.has("joint"):
                e["joint_field"] = sf.get("joint")
                e["joint"] = sf.get("joint").text("a hardpoint of the wheel carrier")
            if sf.has("direction"):
                d = np.array(sf.get("direction").vector(3, "a direction [x, y, z]"), float)
                if not np.linalg.norm(d) > 1e-9:
                    raise sf.get("direction").error("a zero vector", "a non-zero direction [x, y, z]")
                e["direction"] = d / np.linalg.norm(d)
        out[str(name)] = e
    return out


def _rot(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _solve_angle(f, target):
    """The angle (rad) x with f(x) = target, f smooth and monotonic near 0 (secant from 0)."""
    x0, x1 = 0.0, 1e-3
    f0, f1 = f(x0) - target, f(x1) - target
    for _ in range(60):
        if abs(f1) <= TOL_DEG * 0.01 or f1 == f0:
            break
        x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
        f1 = f(x1) - target
    return x1


def align_wheel(model, wheel, spec) -> dict:
    """The adjusted hardpoints ``{name: xyz}`` and spin axis of one wheel (module docstring), with
    what the adjusters did: ``{"hardpoints", "spin_axis", "trackrod_change_mm", "shim_mm", "turns_deg"}``."""
    f = spec["field"]
    s = wheel.side_sign
    if wheel.spin_axis is None:
        raise f.error("an alignment of a wheel without a declared spin axis",
                      "wheel.static_camber_deg / static_toe_deg or wheel.spin_axis (the angles aligned are its)")
    if len(wheel.steering_axis) != 2:
        raise f.error("an alignment of a wheel without wheel.steering_axis",
                      "wheel.steering_axis: [upper, lower] (toe turns the carrier about it, camber about its pivot)")
    carrier = next(e for e in model.entities if e.name == wheel.carrier)
    names = list(dict.fromkeys(list(carrier.points) + ([wheel.spin_axis_point] if wheel.spin_axis_point else [])))
    hp = {n: np.array(model.hardpoints[n], float) for n in names}
    up, low = wheel.steering_axis
    fixed = {n: np.array(model.hardpoints[n], float) for n in (up, low)}
    joint = spec["joint"] or up
    if joint not in hp:
        raise (spec.get("joint_field") or f).error(f"the joint {joint!r}, not a point of the carrier {wheel.carrier!r}",
                                                   "a hardpoint of the carrier (" + ", ".join(names) + ")")
    pivot = low if joint != low else up
    d = spec["direction"] if spec["direction"] is not None else np.array([0.0, float(s), 0.0])
    a = np.array(wheel.spin_axis, float)

    def point(n):
        return hp[n] if n in hp else fixed[n]

    def turn(R, about, keep):  # the points on the turn's axis (``keep``) stay exactly where they are
        for n in hp:
            if n not in keep:
                hp[n] = about + R @ (hp[n] - about)
        return R @ a

    turns = {"toe": 0.0, "camber": 0.0}
    for _ in range(50):
        cam, toe = static_angles_deg(a, s)
        done = True
        if spec["camber_deg"] is not None and abs(cam - spec["camber_deg"]) > TOL_DEG:
            P = point(pivot)
            n = np.cross(point(joint) - P, d)
            if not np.linalg.norm(n) > 1e-9:
                raise (spec.get("joint_field") or f).error(
                    f"a shim direction along the lever from {pivot!r} to {joint!r}",
                    "a direction across that lever (the joint must move sideways to turn the carrier)")
            b = _solve_angle(lambda x: static_angles_deg(_rot(n, x) @ a, s)[0], spec["camber_deg"])
            a = turn(_rot(n, b), P, (pivot,))
            turns["camber"] += math.degrees(b)
            done = False
        cam, toe = static_angles_deg(a, s)
        if spec["toe_deg"] is not None and abs(toe - spec["toe_deg"]) > TOL_DEG:
            P = point(low)
            k = point(up) - P
            psi = _solve_angle(lambda x: static_angles_deg(_rot(k, x) @ a, s)[1], spec["toe_deg"])
            a = turn(_rot(k, psi), P, (up, low))
            turns["toe"] += math.degrees(psi)
            done = False
        if done:
            break
    cam, toe = static_angles_deg(a, s)
    for key, v in (("camber_deg", cam), ("toe_deg", toe)):
        if spec[key] is not None and abs(v - spec[key]) > 1e-9:
            raise f.error(f"an alignment that does not converge ({key} {v:.6g} against {spec[key]:g})",
                          "targets the linkage can reach by turning the carrier")
    if max(abs(t) for t in turns.values()) > MAX_ANGLE_DEG:
        raise f.error(f"an adjustment of {max(abs(t) for t in turns.values()):.3g} deg",
                      f"targets within {MAX_ANGLE_DEG:g} deg of the model's own angles")
    moved = {n: p for n, p in hp.items() if not np.array_equal(p, np.asarray(model.hardpoints[n], float))}
    rods = {}
    for r in model.spring_rods:
        if r.role == "trackrod" and (r.ends[0] in moved or r.ends[1] in moved):
            p = [moved.get(e, np.asarray(model.hardpoints[e], float)) for e in r.ends]
            rods[r.name] = float(np.linalg.norm(p[1] - p[0]) - r.length_mm)
    return {"hardpoints": moved, "spin_axis": tuple(float(v) for v in a), "trackrod_change_mm": rods,
            "shim_mm": float(np.linalg.norm(hp[joint] - np.asarray(model.hardpoints[joint], float))),
            "turns_deg": turns, "camber_deg": cam, "toe_deg": toe}


_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def adjusted_text(text: str, file: str, adjustments: dict, angle_wheels: dict) -> str:
    """The file text with each moved hardpoint's ``NAME: [x, y, z]`` rewritten (its old value in a
    comment) and, for wheels whose spin axis is given by angles, ``static_camber_deg`` and
    ``static_toe_deg`` set to the aligned angles. ``angle_wheels``: ``{wheel: (camber, toe)}``."""
    lines = text.splitlines(keepends=True)
    for adj in adjustments.values():
        for name, p in adj["hardpoints"].items():
            pat = re.compile(r"^(\s*" + re.escape(name) + r"\s*:\s*)\[([^\]]*)\]")
            hits = [i for i, ln in enumerate(lines) if pat.match(ln)]
            if len(hits) != 1:
                raise ValueError(f"{file}: alignment: the hardpoint {name!r} is not written on one line as "
                                 f"'{name}: [x, y, z]'; write it so, the aligned value replaces it")
            i = hits[0]
            m = pat.match(lines[i])
            new = m.group(1) + "[" + ", ".join(repr(float(v) + 0.0) for v in p) + "]"
            rest = lines[i][m.end():]
            eol = "\n" if rest.endswith("\n") else ""
            lines[i] = f"{new}  # aligned (was [{m.group(2).strip()}]){rest.rstrip(chr(10))}{eol}"
    out = "".join(lines)
    for wname, (cam, toe) in angle_wheels.items():
        for key, v in (("static_camber_deg", cam), ("static_toe_deg", toe)):
            out, n = re.subn(r"(\b" + key + r"\s*:\s*)(" + _NUM + ")", lambda m: m.group(1) + repr(float(v)), out,
                             count=1)
            if n != 1:
                raise ValueError(f"{file}: alignment of {wname!r}: wheel.{key} is not written in the file; "
                                 "write both static_camber_deg and static_toe_deg (the aligned values replace them)")
    return out


def aligned_text(model, fld, text: str, file: str) -> str:
    """The file text of ``model`` aligned as its ``alignment:`` field ``fld`` asks (a single corner)."""
    specs = parse_alignment(fld, [w.name for w in model.wheels])
    adjustments, angles = {}, {}
    for w in model.wheels:
        if w.name in specs:
            adj = adjustments[w.name] = align_wheel(model, w, specs[w.name])
            if w.spin_axis_point:  # a hardpoint of the carrier: turned with it, nothing else to write
                continue
            angles[w.name] = (adj["camber_deg"], adj["toe_deg"])
    try:
        return adjusted_text(text, file, adjustments, angles)
    except ValueError as e:
        raise fld.error(str(e).split(": ", 1)[-1], "hardpoints written one a line as NAME: [x, y, z]") from None


__all__ = ["KEYS", "parse_alignment", "align_wheel", "adjusted_text", "aligned_text"]
