"""Geometry metrics (virtual_kc.analysis.metrics) against computations no solver did.

- by hand from the hardpoints at the design position of the paper's double wishbone and of the
  MacPherson (0.01 deg / 0.01 mm);
- planar models (every point in one plane, the joints' axes normal to it) against the textbook
  2-D graphical construction of the instant centre, roll centre and anti-dive (0.1 mm / 0.1 %), at
  design and after a wheel travel;
- the screw-axis fallback against the two-point axis where they coincide (rigid-link limit);
- a right wheel reports what its mirror-image left wheel reports;
- under load the axis metrics are those of the deformed hardpoints the solver reports.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from virtual_kc.errors import ConfigError
from virtual_kc.analysis.metrics import carrier_twists, design_metrics, geometry_channels, state_metrics
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc import LoadCase, PointLoad, solve
from virtual_kc.model.equations import Action

BUNDLED = ("double_wishbone", "double_wishbone_nonlinear", "macpherson", "macpherson_right", "multilink_5link",
           "integral_link")


def _hand_axis_metrics(top, low, wc, cp):
    """Caster, KPI, scrub, trail, offset of a left wheel with no toe, written out from the points."""
    dx, dy, dz = (top[i] - low[i] for i in range(3))
    caster = math.degrees(math.atan(-dx / dz))
    kpi = math.degrees(math.atan(-dy / dz))
    t = (cp[2] - low[2]) / dz  # the axis meets the ground z = z_CP
    gx, gy = low[0] + t * dx, low[1] + t * dy
    t_wc = (wc[2] - low[2]) / dz
    return {"caster_deg": caster, "kingpin_inclination_deg": kpi, "scrub_radius_mm": cp[1] - gy,
            "caster_trail_mm": gx - cp[0], "kingpin_offset_wc_mm": wc[1] - (low[1] + t_wc * dy)}


@pytest.mark.parametrize("name, top, low, wc, cp, expect", [
    # paper's double wishbone: UAW (-30, 660, 450), LAW (30, 700, 200): axis (-60, -40, 250)
    ("double_wishbone", (-30, 660, 450), (30, 700, 200), (0, 750, 320), (0, 750, 0),
     {"caster_deg": 13.4957, "kingpin_inclination_deg": 9.0903, "scrub_radius_mm": 18.0,
      "caster_trail_mm": 78.0, "kingpin_offset_wc_mm": 69.2}),
    # MacPherson: strut top (-30, 560, 720), lower ball joint (0, 700, 150): axis (-30, -140, 570)
    ("macpherson", (-30, 560, 720), (0, 700, 150), (0, 760, 310), (0, 760, 0),
     {"caster_deg": 3.0128, "kingpin_inclination_deg": 13.7995, "scrub_radius_mm": 23.158,
      "caster_trail_mm": 7.895, "kingpin_offset_wc_mm": 99.298}),
])
def test_design_axis_metrics_equal_the_hand_calculation(name, top, low, wc, cp, expect):
    m = load_model(name)
    got = design_metrics(m)
    hand = _hand_axis_metrics(top, low, wc, cp)
    for k, v in hand.items():
        tol = 0.01
        assert abs(got[k] - v) < tol, (k, got[k], v)
        assert abs(v - expect[k]) < 0.001, (k, v, expect[k])  # the numbers of the docs page


def test_every_bundled_model_reports_finite_metrics_at_design_and_in_a_solve():
    for name in BUNDLED:
        m = load_model(name)
        d = design_metrics(m)
        for k in ("caster_deg", "kingpin_inclination_deg", "scrub_radius_mm", "caster_trail_mm",
                  "kingpin_offset_wc_mm", "roll_centre_height_mm", "fv_swing_arm_mm", "sv_swing_arm_mm"):
            assert math.isfinite(d[k]), (name, k)
        assert (("anti_dive_pct" in d) == (m.hardpoints[m.wheel.contact_patch][0] > -1000)), name
        r = solve(m, LoadCase(preload_factor=1.0))
        assert r.converged
        assert all(math.isfinite(v) for v in r.channels.values()), name
        assert set(d) <= set(r.channels), name


def test_right_wheel_reports_what_its_mirror_image_left_wheel_reports():
    left, right = load_model("macpherson"), load_model("macpherson_right")
    dl, dr = design_metrics(left), design_metrics(right)
    assert dl.keys() == dr.keys()
    for k in dl:
        assert dl[k] == pytest.approx(dr[k], abs=1e-9), k
    # a mirrored load (outward lateral force and a rack travel towards the wheel's side)
    rl = solve(left, LoadCase(loads=(PointLoad("knuckle", "CP", (0.0, 2500.0, 0.0)),), rack_mm=3.0))
    rr = solve(right, LoadCase(loads=(PointLoad("knuckle", "CP", (0.0, -2500.0, 0.0)),), rack_mm=-3.0))
    assert rl.converged and rr.converged
    for k in dl:
        sign = -1.0 if k == "dSteer_deg" else 1.0  # ISO 8855 steer angle: positive left on both sides
        assert rl.channels[k] == pytest.approx(sign * rr.channels[k], abs=1e-7), k
    assert abs(rl.channels["dSteer_deg"]) > 0.1  # the rack really steered


def _without_axis(m):
    return replace(m, wheel=replace(m.wheel, steering_axis=()))


@pytest.mark.parametrize("name", ["double_wishbone"])
def test_screw_axis_gives_the_two_point_axis_in_the_rigid_link_limit(name):
    """With the spring travel locked, the carrier steers about the two ball joints (DW) or the top
    mount and the ball joint (MacPherson) once the links are rigid. The elastic model deviates by
    the bushings' deflection under the steering forces, proportional to their compliance: scaling
    every translational rate by k divides the deviation by k. So the test checks the first-order
    convergence and a 1e-5 deg / 1e-4 mm agreement at k = 1e6."""
    m = load_model(name)
    declared = design_metrics(m)
    keys = ("caster_deg", "kingpin_inclination_deg", "scrub_radius_mm", "caster_trail_mm", "kingpin_offset_wc_mm")
    errs = {}
    for k in (1e3, 1e4, 1e6):
        screw = design_metrics(_without_axis(m.with_translational_scale(k)))
        errs[k] = np.array([screw[c] - declared[c] for c in keys])
    e3, e4 = np.abs(errs[1e3]).max(), np.abs(errs[1e4]).max()
    assert 7.0 < e3 / e4 < 13.0, (e3, e4)  # deviation proportional to the compliance
    assert np.all(np.abs(errs[1e6][:2]) < 1e-5), errs[1e6]
    assert np.all(np.abs(errs[1e6][2:]) < 1e-4), errs[1e6]
    # the unscaled model's screw axis is a different, elastic axis: the test above can fail
    screw1 = design_metrics(_without_axis(m))
    assert abs(screw1["caster_deg"] - declared["caster_deg"]) > 10 * abs(errs[1e6][0])


def test_macpherson_screw_axis_is_the_strut_axis_to_the_rotational_stiffness_floor():
    """On the MacPherson the translational limit leaves a floor of about 4e-4 deg / 1e-3 mm: the
    top mount's and ball joint's rotational rates (5 to 250 N*mm/deg, which a kinematic model takes
    as zero) against the lower arm bushings' (3000 to 40000 N*mm/deg). Scaling the chassis-side
    rotational rates up by 1e3 (a top mount that no longer turns freely) raises it 30-fold."""
    m = load_model("macpherson")
    declared = design_metrics(m)
    keys = ("caster_deg", "kingpin_inclination_deg", "scrub_radius_mm", "caster_trail_mm", "kingpin_offset_wc_mm")
    stiff = m.with_translational_scale(1e4)
    screw = design_metrics(_without_axis(stiff))
    err = np.array([screw[c] - declared[c] for c in keys])
    assert np.all(np.abs(err[:2]) < 1e-3) and np.all(np.abs(err[2:]) < 2e-3), err
    locked_top = design_metrics(_without_axis(stiff.with_bushing_scale(1e3, "chassis", "all", ("rx", "ry", "rz"))))
    assert abs(locked_top["caster_trail_mm"] - declared["caster_trail_mm"]) > 10 * abs(err[3])


# ------------------------------------------------------------------------------------------------
# planar models
# ------------------------------------------------------------------------------------------------
def _planar_text(plane: str, points: dict, vehicle: str) -> str:
    """A four-bar suspension whose every point lies in one plane, all joints revolute about the
    plane's normal (rates 1e7 N/mm, 1e9 N*mm/deg; about the normal 1 N*mm/deg), spring 30 N/mm."""
    free = {"front": "rx", "side": "ry"}[plane]
    rev = {d: 1.0e7 for d in ("x", "y", "z")}
    rev.update({d: (1.0 if d == free else 1.0e9) for d in ("rx", "ry", "rz")})
    rev_txt = "{" + ", ".join(f"{k}: {v:g}" for k, v in rev.items()) + "}"
    hp = "\n".join(f"  {k}: [{v[0]}, {v[1]}, {v[2]}]" for k, v in points.items())
    return f"""
name: planar_{plane}
units: {{length: mm, force: N, moment: N*mm, angle: deg}}
side: left
hardpoints:
{hp}
bushing_types:
  revolute: {rev_txt}
bodies:
  upper_arm: {{points: [Uc, Uw]}}
  lower_arm: {{points: [Lc, Lw, Sw]}}
  upright: {{points: [Uw, Lw, WC, CP]}}
spring_rods:
  spring: {{role: spring, ends: [Sc, Sw], axial: 30}}
bushings:
  Uc: {{connects: [chassis, upper_arm], at: Uc, stiffness: revolute}}
  Uw: {{connects: [upper_arm, upright], at: Uw, stiffness: revolute}}
  Lc: {{connects: [chassis, lower_arm], at: Lc, stiffness: revolute}}
  Lw: {{connects: [lower_arm, upright], at: Lw, stiffness: revolute}}
  Sc: {{connects: [chassis, spring], at: Sc, stiffness: ball_joint}}
  Sw: {{connects: [lower_arm, spring], at: Sw, stiffness: ball_joint}}
wheel: {{carrier: upright, centre: WC, contact_patch: CP, steering_axis: [Uw, Lw]}}
{vehicle}
"""


FRONT_VIEW = {"Uc": (0, 450, 480), "Uw": (0, 700, 520), "Lc": (0, 350, 180), "Lw": (0, 720, 160),
              "Sc": (0, 560, 600), "Sw": (0, 600, 175), "WC": (0, 760, 320), "CP": (0, 760, 0)}
SIDE_VIEW = {"Uc": (-300, 700, 420), "Uw": (-30, 700, 460), "Lc": (-320, 700, 210), "Lw": (40, 700, 170),
             "Sc": (-100, 700, 600), "Sw": (-100, 700, 185), "WC": (0, 700, 320), "CP": (0, 700, 0)}
VEHICLE = """vehicle: {{wheelbase_mm: 2600, cg_height_mm: 500, brake_front_fraction: 0.6, brakes: {brakes},
          drive_front_fraction: 0.5}}"""


def _intersect(p1, p2, q1, q2):
    """Intersection of the 2-D lines p1-p2 and q1-q2 (the graphical construction)."""
    a = np.array([[p2[0] - p1[0], q1[0] - q2[0]], [p2[1] - p1[1], q1[1] - q2[1]]], float)
    t = np.linalg.solve(a, np.array([q1[0] - p1[0], q1[1] - p1[1]], float))
    return np.array(p1, float) + t[0] * (np.array(p2, float) - np.array(p1, float))


def _points(result_or_model, plane):
    """The four joints, WC and CP in the plane's 2-D coordinates (front: (y, z); side: (x, z))."""
    if hasattr(result_or_model, "hardpoints_mm"):
        hp = result_or_model.hardpoints_mm
        get = {"Uc": hp["upper_arm/Uc"], "Uw": hp["upper_arm/Uw"], "Lc": hp["lower_arm/Lc"],
               "Lw": hp["lower_arm/Lw"], "WC": hp["upright/WC"], "CP": hp["upright/CP"]}
    else:
        get = {k: result_or_model.hardpoints[k] for k in ("Uc", "Uw", "Lc", "Lw", "WC", "CP")}
    i = 1 if plane == "front" else 0
    return {k: np.array([v[i], v[2]], float) for k, v in get.items()}


def _at_travel(m, travel_mm):
    """(channels, their hardpoint source): the design position, or a solve after ``travel_mm`` of bump."""
    if travel_mm is None:
        return design_metrics(m), m
    r = solve(m, LoadCase(preload_factor=0.0, wheel_travel_mm=travel_mm))
    assert r.converged
    assert r.channels["dZ_mm"] == pytest.approx(travel_mm, abs=0.05)
    return r.channels, r


@pytest.mark.parametrize("travel_mm", [None, 15.0, -20.0])
def test_planar_front_view_instant_centre_and_roll_centre_equal_the_graphical_construction(travel_mm):
    m = model_from_text(_planar_text("front", FRONT_VIEW, ""), "planar_front.yaml")
    ch, src = _at_travel(m, travel_mm)
    p = _points(src, "front")
    ic = _intersect(p["Uc"], p["Uw"], p["Lc"], p["Lw"])
    cp = p["CP"]
    rc = cp[1] + (ic[1] - cp[1]) * (0.0 - cp[0]) / (ic[0] - cp[0])  # the line CP-IC at Y = 0
    assert ch["fv_swing_arm_mm"] == pytest.approx(cp[0] - ic[0], abs=0.1)
    assert ch["fv_ic_height_mm"] == pytest.approx(ic[1] - cp[1], abs=0.1)
    assert ch["roll_centre_height_mm"] == pytest.approx(rc - cp[1], abs=0.1)
    assert 50 < rc - cp[1] < 200 and 1000 < cp[0] - ic[0] < 3000  # a real, finite construction
    # the design is not a special case: the instant centre moves with the travel
    if travel_mm is not None:
        ic0 = _intersect(*(_points(m, "front")[k] for k in ("Uc", "Uw", "Lc", "Lw")))
        assert abs(ic0[0] - ic[0]) > 10.0


@pytest.mark.parametrize("travel_mm", [None, 15.0])
@pytest.mark.parametrize("brakes", ["outboard", "inboard"])
@pytest.mark.parametrize("axle", ["front", "rear"])
def test_planar_side_view_anti_features_equal_the_graphical_construction(travel_mm, brakes, axle):
    pts = dict(SIDE_VIEW)
    if axle == "rear":  # the same linkage turned round onto the rear axle (X -> -X - wheelbase)
        pts = {k: (-v[0] - 2600, v[1], v[2]) for k, v in pts.items()}
    m = model_from_text(_planar_text("side", pts, VEHICLE.format(brakes=brakes)), "planar_side.yaml")
    ch, src = _at_travel(m, travel_mm)
    p = _points(src, "side")
    # no rotation in the front view: its instant centre is at infinity, reported as +-1 km, finite
    assert abs(ch["fv_swing_arm_mm"]) == 1.0e6 and all(math.isfinite(v) for v in ch.values())
    ic = _intersect(p["Uc"], p["Uw"], p["Lc"], p["Lw"])
    cp, wc = p["CP"], p["WC"]
    towards_centre = 1.0 if axle == "front" else -1.0  # the IC lies behind a front, ahead of a rear wheel
    assert ch["sv_swing_arm_mm"] == pytest.approx(cp[0] - ic[0], abs=0.1)
    assert ch["sv_ic_height_mm"] == pytest.approx(ic[1] - cp[1], abs=0.1)
    brake_point = cp if brakes == "outboard" else wc
    tan_brake = (ic[1] - brake_point[1]) / (towards_centre * (brake_point[0] - ic[0]))
    tan_drive = (ic[1] - wc[1]) / (towards_centre * (wc[0] - ic[0]))
    lever = 2600 / 500 * 100
    if axle == "front":
        assert ch["anti_dive_pct"] == pytest.approx(0.6 * tan_brake * lever, abs=0.1)
        assert ch["anti_lift_pct"] == pytest.approx(0.5 * tan_drive * lever, abs=0.1)
        assert "anti_squat_pct" not in ch
    else:
        assert ch["anti_lift_pct"] == pytest.approx(0.4 * tan_brake * lever, abs=0.1)
        assert ch["anti_squat_pct"] == pytest.approx(0.5 * tan_drive * lever, abs=0.1)
        assert "anti_dive_pct" not in ch
    assert abs(ch[("anti_dive_pct" if axle == "front" else "anti_lift_pct")]) > 3.0  # not a trivial zero


def test_axis_metrics_under_load_are_those_of_the_deformed_hardpoints():
    m = load_model("double_wishbone")
    r = solve(m, LoadCase(loads=(PointLoad("upright", "CP", (-1000.0, 1500.0, 0.0)),), preload_factor=1.0))
    assert r.converged
    hp = r.hardpoints_mm
    top, low, wc, cp = hp["upright/UAW"], hp["upright/LAW"], hp["upright/WC"], hp["upright/CP"]
    # the wheel heading turns with the deformed carrier: measure scrub and trail along it
    R = r.wheel_rotation
    head = np.array([R[1, 1], -R[0, 1], 0.0]) / math.hypot(R[0, 1], R[1, 1])
    lat = np.array([-head[1], head[0], 0.0])
    u = (top - low) / np.linalg.norm(top - low)
    g = low + u * (cp[2] - low[2]) / u[2]
    pw = low + u * (wc[2] - low[2]) / u[2]
    ch = r.channels
    assert ch["caster_deg"] == pytest.approx(math.degrees(math.atan2(-u[0], u[2])), abs=1e-9)
    assert ch["kingpin_inclination_deg"] == pytest.approx(math.degrees(math.atan2(-u[1], u[2])), abs=1e-9)
    assert ch["scrub_radius_mm"] == pytest.approx(-(g - cp) @ lat, abs=1e-9)
    assert ch["caster_trail_mm"] == pytest.approx((g - cp) @ head, abs=1e-9)
    assert ch["kingpin_offset_wc_mm"] == pytest.approx((wc - pw) @ lat, abs=1e-9)
    d = design_metrics(m)
    assert abs(ch["caster_deg"] - d["caster_deg"]) > 0.05  # the load really deformed the geometry
    assert ch["dTrack_cp_mm"] == pytest.approx(cp[1] - m.hardpoints["CP"][1], abs=1e-12)


def test_motion_ratio_and_contact_patch_track_rate_match_a_finite_difference_of_the_sweep():
    """The twist-based rates (per mm of wheel-centre bump) against two neighbouring solves."""
    m = load_model("macpherson")
    res = [solve(m, LoadCase(preload_factor=1.0, wheel_travel_mm=t)) for t in (-0.5, 0.0, 0.5)]
    assert all(r.converged for r in res)
    dz = res[2].channels["dZ_mm"] - res[0].channels["dZ_mm"]
    mr = (res[2].channels["strut.deformation_mm"] - res[0].channels["strut.deformation_mm"]) / dz
    assert res[1].channels["strut.motion_ratio"] == pytest.approx(mr, rel=1e-4)
    # roll centre height = half track * d(track at the contact patch)/d(bump) for a symmetric axle
    dtr = (res[2].channels["dTrack_cp_mm"] - res[0].channels["dTrack_cp_mm"]) / dz
    y_cp = res[1].hardpoints_mm["knuckle/CP"][1]
    assert res[1].channels["roll_centre_height_mm"] == pytest.approx(y_cp * dtr, rel=2e-3)


def test_pure_function_takes_plain_data():
    m = load_model("double_wishbone")
    r = solve(m, LoadCase(preload_factor=1.0))
    tw = carrier_twists(m, r.x, r.action)
    ch = geometry_channels(m.wheel, m.side_sign, dict(m.hardpoints), dict(r.hardpoints_mm), r.wheel_rotation,
                           vehicle=None, bump=tw["bump"])
    assert "anti_dive_pct" not in ch  # no vehicle data
    full = state_metrics(r)
    for k, v in ch.items():
        assert v == pytest.approx(full[k], abs=1e-9), k
    no_twist = geometry_channels(m.wheel, m.side_sign, m.hardpoints, r.hardpoints_mm, r.wheel_rotation)
    assert "roll_centre_height_mm" not in no_twist and "caster_deg" in no_twist


# ------------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------------
def _dw_text(wheel_extra="", vehicle=""):
    text = load_model("double_wishbone").source_text
    text = text.replace("steering_axis: [UAW, LAW]", wheel_extra)
    start = text.index("vehicle:")
    return text[:start] + vehicle


@pytest.mark.parametrize("axis, found", [
    ("steering_axis: [UAW, NOPE]", "the unknown hardpoint 'NOPE'"),
    ("steering_axis: [Sc, LAW]", "neither the carrier"),
    ("steering_axis: [LAW, UAW]", "not above the lower point"),
    ("steering_axis: [UAW]", "a list of 1 items"),
])
def test_bad_steering_axis_is_a_one_line_error_with_the_line(axis, found):
    text = _dw_text(axis)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "steering_axis" in t)
    with pytest.raises(ConfigError) as e:
        model_from_text(text, "dw.yaml")
    msg = str(e.value)
    assert found in msg and "dw.yaml" in msg and str(line) in msg and "steering_axis" in msg
    assert "\n" not in msg.strip()


@pytest.mark.parametrize("vehicle, found", [
    ("vehicle: {wheelbase_mm: 2700, cg_height_mm: 550, brake_front_fraction: 1.7}", "the fraction 1.7"),
    ("vehicle: {wheelbase_mm: -2700, cg_height_mm: 550, brake_front_fraction: 0.7}", "the number -2700"),
    ("vehicle: {wheelbase_mm: 2700, cg_height_mm: 550}", "brake_front_fraction"),
    ("vehicle: {wheelbase_mm: 2700, cg_height_mm: 550, brake_front_fraction: 0.7, brakes: inside}", "'inside'"),
    ("vehicle: {wheelbase: 2700, cg_height_mm: 550, brake_front_fraction: 0.7}", "did you mean"),
])
def test_bad_vehicle_block_is_a_one_line_error(vehicle, found):
    with pytest.raises(ConfigError) as e:
        model_from_text(_dw_text("steering_axis: [UAW, LAW]", vehicle + "\n"), "dw.yaml")
    assert found in str(e.value) and "vehicle" in str(e.value)


def test_design_values_in_summary_json_and_as_the_reports_first_table():
    from virtual_kc.report.run_report import _report_parts
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import iter_steps
    from virtual_kc.kc.sequence_file import sequence_from_text
    m = load_model("macpherson")
    seq = sequence_from_text("name: one\nmodel: macpherson.yaml\nphases:\n  - name: static\n    steps:\n"
                             "      - {label: static, Fz_N: 4000}\n", "one.yaml")
    rows = [row_of(s) for s in iter_steps(m, seq)]
    summary = summary_from_rows(rows, run_meta(m, seq))
    g = summary["model"]["design_geometry"]
    assert g["steering_axis"] == "declared [strut_top, LCA_ball]"
    assert g["values"]["caster_deg"] == pytest.approx(3.0128, abs=1e-4)
    assert "dSteer_deg" not in g["values"]  # a displacement, zero at design by definition
    assert "caster_deg" in rows[0] and float(rows[0]["caster_deg"]) != pytest.approx(g["values"]["caster_deg"])
    page = "".join(_report_parts(model=m, sequence_text="", summary=summary, plots=(), geometry_png=None, notes=(),
                                 geometry_text=""))
    first = page.index("<table>")
    assert page.index("Geometry at the design position") < first < page.index("<th>model</th>")
    assert "<th>kingpin_inclination_deg</th><td>13.7995</td>" in page


def test_axle_roll_centre_from_both_sides_lines():
    """The axle form of the roll centre: on the mirrored MacPherson pair it is the single-corner
    value on Y = 0; with one side's geometry changed it is the crossing of the two lines, by hand."""
    from virtual_kc.analysis.metrics import axle_roll_centre
    out = []
    for name in ("macpherson", "macpherson_right"):
        m = load_model(name)
        tw = carrier_twists(m, np.zeros(m.n_unknowns), Action())["bump"]
        cp = m.hardpoints["CP"]
        out.append((cp, tw.velocity_of(cp)))
    y, z = axle_roll_centre(out[0][0], out[0][1], out[1][0], out[1][1])
    assert y == pytest.approx(0.0, abs=1e-9)
    assert z == pytest.approx(design_metrics(load_model("macpherson"))["roll_centre_height_mm"], abs=1e-9)
    # asymmetric: left line through (760, 0) with slope 0.2, right through (-700, 10) with slope -0.1
    y, z = axle_roll_centre((0, 760, 0), (0, -0.2, 1.0), (0, -700, 10), (0, 0.1, 1.0))
    # the lines normal to (v_y, v_z): left z = 0.2 (y - 760), right z = 10 - 0.1 (y + 700)
    yy = (10 + 0.2 * 760 + 0.1 * (-700)) / (0.2 + 0.1)  # 0.2 (y - 760) = 10 - 0.1 (y + 700)
    assert y == pytest.approx(yy) and z == pytest.approx(0.2 * (yy - 760))
    assert axle_roll_centre((0, 760, 0), (0, -0.2, 1.0), (0, -760, 0), (0, -0.2, 1.0)) is None  # parallel
