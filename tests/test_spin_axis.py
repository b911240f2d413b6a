"""The wheel's spin axis (virtual_kc.model.wheel_axes): toe and camber of a cambered, toed wheel.

Checked on a corner written here (its own names and hardpoints, not a bundled file):

- at design a cambered and toed corner reads its static camber and toe absolutely, with zero change;
- the channels along a bump sweep equal the angles of the spin axis taken from the solved carrier
  rotation, computed here from first principles (toe: the axis' angle in the top view; camber: the
  wheel plane's inclination), to 1e-9 deg, and so do the fitted bump steer and camber gain;
- turning the whole corner rigidly about Z by delta changes toe by exactly delta (at design and in
  every solved bump state), whatever the static camber, and leaves camber, scrub, trail and the
  kingpin offset unchanged (the heading follows the spin axis);
- the two ways of declaring the axis (angles, a hardpoint) give the same channels;
- a mirrored axle gives mirrored angles;
- the rotation rows of the wheel-centre compliance are the channels' rates under a small wrench;
- the wheel pose (what ROS, MCAP, Rerun and the report draw) has the real spin axis as its Y axis;
- bad declarations get one clear line naming the field.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.errors import ConfigError
from virtual_kc.analysis.compliance import wheel_compliance_matrix
from virtual_kc.kc.gradients import fit_one
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.model.loading import model_from_text

# A corner of its own: an SLA front corner with its own names and points (mm), left side.
POINTS = {
    "top_fore": (60, 420, 500), "top_aft": (-170, 430, 495), "top_ball": (-20, 650, 470),
    "low_fore": (10, 320, 200), "low_aft": (-280, 340, 215), "low_ball": (20, 690, 185),
    "tie_in": (130, 390, 260), "tie_out": (115, 670, 250),
    "coil_top": (0, 430, 690), "coil_seat": (-10, 590, 205),
    "hub": (5, 760, 330), "patch": (5, 774.5, 0),
}


def corner_text(wheel_extra: str = "", points=None, rack_axis=(0.0, 1.0, 0.0), bushing_yaw_deg: float = 0.0,
                extra_points: dict | None = None) -> str:
    pts = dict(points or POINTS)
    pts.update(extra_points or {})
    hp = "\n".join(f"  {k}: [{', '.join(repr(float(v)) for v in xyz)}]" for k, xyz in pts.items())
    o = f"orientation_deg: [0, 0, {bushing_yaw_deg!r}], "
    bu = "\n".join(f"  {n}: {{connects: [{a}, {b}], at: {n}, {o}stiffness: {t}}}" for n, a, b, t in (
        ("top_fore", "chassis", "top_link", "soft"), ("top_aft", "chassis", "top_link", "soft"),
        ("top_ball", "top_link", "knuckle", "ball"), ("low_fore", "chassis", "bottom_link", "soft"),
        ("low_aft", "chassis", "bottom_link", "soft"), ("low_ball", "bottom_link", "knuckle", "ball"),
        ("tie_in", "rack", "tie", "soft"), ("tie_out", "tie", "knuckle", "ball"),
        ("coil_top", "chassis", "coil", "soft"), ("coil_seat", "bottom_link", "coil", "ball")))
    return f"""
name: my_sla_corner
units: {{length: mm, force: N, moment: N*mm, angle: deg}}
side: left
hardpoints:
{hp}
bushing_types:
  soft: {{x: 1500, y: 2500, z: 2500, rx: 2000, ry: 40000, rz: 40000}}
  ball: {{x: 8000, y: 8000, z: 8000, rx: 200, ry: 200, rz: 200}}
bodies:
  top_link: {{points: [top_fore, top_aft, top_ball]}}
  bottom_link: {{points: [low_fore, low_aft, low_ball, coil_seat]}}
  knuckle: {{points: [top_ball, low_ball, tie_out, hub, patch]}}
spring_rods:
  coil: {{role: spring, ends: [coil_top, coil_seat], axial: {{type: linear, rate: 45}}, preload: {{force_N: 5200}}}}
  tie: {{role: trackrod, ends: [tie_in, tie_out], axial: {{type: linear, rate: 8000}}}}
bushings:
{bu}
rack: {{axis: [{', '.join(repr(float(v)) for v in rack_axis)}]}}
wheel: {{carrier: knuckle, centre: hub, contact_patch: patch, radius_mm: 330, steering_axis: [top_ball, low_ball]{wheel_extra}}}
"""


def model(wheel_extra=", static_camber_deg: -2.0, static_toe_deg: 0.3", **kw):
    return model_from_text(corner_text(wheel_extra, **kw), "my_sla_corner.yaml")


def spin_axis_angles_deg(R, a0, side_sign=1):
    """Camber and toe (ISO 8855, deg) of the outward spin axis a0 turned by R, from first principles:
    toe is the angle of the axis in the top view (positive toe-in: the wheel's front turned inward,
    so the outward axis points forward), camber the inclination of the wheel plane (the plane
    normal to the axis) to the vertical, positive top outward."""
    a = np.asarray(R, float) @ np.asarray(a0, float)
    a = a / np.linalg.norm(a)
    toe = math.degrees(math.atan2(a[0], side_sign * a[1]))
    camber = math.degrees(math.asin(-a[2]))  # the angle between the plane and Z is asin(|a . Z|)
    return camber, toe


def a0_of(camber_deg, toe_deg, s=1):
    """The outward spin axis of a wheel at this camber and toe, written out here independently."""
    c, t = math.radians(camber_deg), math.radians(toe_deg)
    # start from the outward Y axis, lean it (top inward for negative camber), then toe it in
    a = np.array([0.0, s * math.cos(c), -math.sin(c)])
    yaw = -s * t  # toe-in turns a left wheel's front towards -Y: a rotation of -t about Z
    Rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    return Rz @ a


SPIN_POINT = np.array(POINTS["hub"], float) + 100.0 * a0_of(-2.0, 0.3)  # 100 mm out along the axis


def test_a_cambered_toed_corner_reads_its_static_angles_at_design_with_zero_change():
    m = model()
    r = solve(m, LoadCase.zero())
    assert r.converged
    ch = r.channels
    assert ch["camber_deg"] == pytest.approx(-2.0, abs=1e-12)
    assert ch["toe_deg"] == pytest.approx(0.3, abs=1e-12)
    for k in ("dCamber_deg", "dToe_deg", "dSWA_deg", "dSteer_deg"):
        assert ch[k] == 0.0, k
    # the declared axis, independently: the outward axis leans down outboard by 2 deg (top inward)
    assert np.allclose(m.wheel.spin_axis, a0_of(-2.0, 0.3), atol=1e-15)
    assert m.wheel.static_angles_deg == pytest.approx((-2.0, 0.3), abs=1e-12)


def test_no_declaration_keeps_the_carrier_y_axis_and_adds_no_channel():
    m = model(wheel_extra="")
    assert m.wheel.spin_axis is None and not m.wheel.has_spin_axis
    r = solve(m, LoadCase.at_wheel(m, (0, 1500, 4000)))
    assert "camber_deg" not in r.channels and "toe_deg" not in r.channels
    rx, ry, rz = np.degrees(r.wheel_angles_rad)  # the paper's carrier angles (Eq. 27), as before
    assert r.channels["dToe_deg"] == float(-rz) and r.channels["dCamber_deg"] == float(-rx)
    assert np.array_equal(r.wheel_rotation, r.body_pose("knuckle")[1])


def _bounce(m):
    seq = load_sequence("bounce")
    return [s for s in iter_steps(m, seq)]


def test_bump_curves_are_the_spin_axis_angles_of_the_solved_rotation():
    m = model()
    a0 = a0_of(-2.0, 0.3)
    seq = load_sequence("bounce")
    travel, toe, camber, toe_here, camber_here = [], [], [], [], []
    for k, step in enumerate(iter_steps(m, seq)):
        assert step.converged
        # the carrier's rotation, solved again here from the step's own inputs
        r = solve(m, LoadCase(wheel_travel_mm=step.inputs["wheel_travel_mm"]))
        R = r.body_pose("knuckle")[1]
        c, t = spin_axis_angles_deg(R, a0)
        assert r.channels["camber_deg"] == pytest.approx(c, abs=1e-9)
        assert r.channels["toe_deg"] == pytest.approx(t, abs=1e-9)
        assert r.channels["dToe_deg"] == pytest.approx(t - 0.3, abs=1e-9)
        assert r.channels["dCamber_deg"] == pytest.approx(c + 2.0, abs=1e-9)
        if k < 20:  # the first up sweep
            travel.append(step.channels["dZ_mm"])
            toe.append(step.channels["dToe_deg"])
            camber.append(step.channels["dCamber_deg"])
            toe_here.append(t - 0.3)
            camber_here.append(c + 2.0)
    # the gradients fitted from the channels equal those fitted from the first-principles angles
    x = np.array(travel)
    slope = lambda y: np.polyfit(x, np.array(y), 1)[0] * 1000.0  # noqa: E731  deg/m
    assert slope(toe) == pytest.approx(slope(toe_here), abs=1e-9)
    assert slope(camber) == pytest.approx(slope(camber_here), abs=1e-9)
    # and the Y axis would not give them: on this corner the difference is tan(camber) x pitch
    no_axis = model(wheel_extra="")
    r = solve(no_axis, LoadCase(wheel_travel_mm=40.0))
    r_axis = solve(m, LoadCase(wheel_travel_mm=40.0))
    assert abs(r.channels["dToe_deg"] - r_axis.channels["dToe_deg"]) > 1e-3


@pytest.mark.parametrize("camber_deg", [0.0, -2.5, 1.5])
def test_turning_the_whole_corner_about_z_changes_toe_by_exactly_that_angle(camber_deg):
    delta = 3.0
    c, s = math.cos(math.radians(delta)), math.sin(math.radians(delta))
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    spin_pt = {"spin_pt": np.array(POINTS["hub"]) + 80.0 * a0_of(camber_deg, 0.2)}
    base = model_from_text(corner_text(", spin_axis: spin_pt", extra_points=spin_pt), "a.yaml")
    turned_pts = {k: tuple(Rz @ np.array(v, float)) for k, v in POINTS.items()}
    turned = model_from_text(corner_text(", spin_axis: spin_pt", points=turned_pts, rack_axis=Rz @ [0, 1.0, 0],
                                         bushing_yaw_deg=delta,
                                         extra_points={"spin_pt": Rz @ spin_pt["spin_pt"]}), "b.yaml")
    assert base.wheel.static_angles_deg[1] == pytest.approx(0.2, abs=1e-12)
    # a left wheel turned anticlockwise (seen from above) by delta toes out by delta
    assert turned.wheel.static_angles_deg[1] == pytest.approx(0.2 - delta, abs=1e-12)
    assert turned.wheel.static_angles_deg[0] == pytest.approx(camber_deg, abs=1e-12)
    for travel in (-50.0, 0.0, 35.0, 70.0):
        a = solve(base, LoadCase(wheel_travel_mm=travel))
        b = solve(turned, LoadCase(wheel_travel_mm=travel))
        assert a.converged and b.converged
        assert b.channels["toe_deg"] - a.channels["toe_deg"] == pytest.approx(-delta, abs=1e-7)
        assert b.channels["dToe_deg"] == pytest.approx(a.channels["dToe_deg"], abs=1e-7)
        assert b.channels["dSteer_deg"] == pytest.approx(a.channels["dSteer_deg"], abs=1e-7)
        for k in ("camber_deg", "dCamber_deg", "dSWA_deg", "scrub_radius_mm", "caster_trail_mm",
                  "kingpin_offset_wc_mm"):
            assert b.channels[k] == pytest.approx(a.channels[k], abs=1e-6), (k, travel)


def test_a_spin_axis_hardpoint_and_the_angles_give_the_same_channels():
    spin_pt = {"axis_out": tuple(SPIN_POINT)}
    by_point = model_from_text(corner_text(", spin_axis: axis_out", extra_points=spin_pt), "p.yaml")
    by_angle = model()
    assert np.allclose(by_point.wheel.spin_axis, by_angle.wheel.spin_axis, atol=1e-14)
    load = LoadCase.at_wheel(by_angle, (-1200, 2500, 4200), (0, 0, 150e3))
    ra, rp = solve(by_angle, load), solve(by_point, LoadCase.at_wheel(by_point, (-1200, 2500, 4200), (0, 0, 150e3)))
    for k in ("camber_deg", "toe_deg", "dCamber_deg", "dToe_deg", "dSWA_deg", "dSteer_deg", "caster_trail_mm"):
        assert rp.channels[k] == pytest.approx(ra.channels[k], abs=1e-9), k


def test_a_study_that_moves_the_spin_axis_point_turns_the_axis():
    spin_pt = {"axis_out": tuple(SPIN_POINT)}
    m = model_from_text(corner_text(", spin_axis: axis_out", extra_points=spin_pt), "p.yaml")
    hp = dict(m.hardpoints)
    hp["axis_out"] = np.array(hp["axis_out"]) + [0.0, 0.0, -1.0]  # 1 mm lower at 100 mm: top 0.57 deg outward
    moved = m.with_parts(hardpoints=hp)
    c0, c1 = m.wheel.static_angles_deg[0], moved.wheel.static_angles_deg[0]
    assert c1 - c0 == pytest.approx(math.degrees(math.asin(1.0 / 100.0)), rel=2e-3)


def test_a_mirrored_axle_reads_mirrored_angles(tmp_path):
    (tmp_path / "my_corner.yaml").write_text(corner_text(", static_camber_deg: -1.7, static_toe_deg: 0.25"))
    (tmp_path / "my_front.yaml").write_text("""
name: my_front
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  fl: {file: my_corner.yaml, suffix: _L}
  fr: {file: my_corner.yaml, suffix: _R, mirror: true}
""")
    m = load_model(str(tmp_path / "my_front.yaml"))
    L, R = m.wheels
    assert R.side == "right"
    assert np.allclose(R.spin_axis, np.array(L.spin_axis) * [1, -1, 1], atol=0)
    assert R.static_angles_deg == pytest.approx(L.static_angles_deg, abs=1e-12)
    assert L.static_angles_deg == pytest.approx((-1.7, 0.25), abs=1e-12)
    for travel in (-40.0, 30.0):
        r = solve(m, LoadCase(wheel_travel_mm=travel))
        for k in ("camber_deg", "toe_deg", "dCamber_deg", "dToe_deg", "dSWA_deg", "dTrack_mm", "scrub_radius_mm"):
            assert r.channels[f"fr.{k}"] == pytest.approx(r.channels[f"fl.{k}"], abs=1e-8), (k, travel)
        assert r.channels["fr.dSteer_deg"] == pytest.approx(-r.channels["fl.dSteer_deg"], abs=1e-8)
    # a side load (outward on both): mirrored too, with the right wheel's Fy mirrored
    loads = LoadCase(loads=(LoadCase.at_wheel(m, (0, 2000, 4000), wheel="fl").loads[0],
                            LoadCase.at_wheel(m, (0, -2000, 4000), wheel="fr").loads[0]))
    r = solve(m, loads)
    for k in ("camber_deg", "toe_deg", "dToe_deg"):
        assert r.channels[f"fr.{k}"] == pytest.approx(r.channels[f"fl.{k}"], abs=1e-8), k


def test_compliance_rotation_rows_are_the_rates_of_the_spin_axis_channels():
    m = model()
    base = LoadCase.at_wheel(m, (0, 0, 4200), at="centre")
    r0 = solve(m, base)
    C = wheel_compliance_matrix(r0)
    s = 1
    h = {0: 5.0, 1: 5.0, 2: 5.0, 3: 2000.0, 4: 2000.0, 5: 2000.0}  # N, N*mm: well inside the linear range
    for j in range(6):
        F = np.array([0, 0, 4200.0, 0, 0, 0])
        ch = []
        for sign in (1.0, -1.0):
            W = F.copy()
            W[j] += sign * h[j]
            r = solve(m, LoadCase.at_wheel(m, W[:3], W[3:], at="centre"))
            ch.append(r.channels)
        d = lambda k: (ch[0][k] - ch[1][k]) / (2 * h[j])  # noqa: E731
        assert C[3, j] == pytest.approx(-s * d("dCamber_deg"), rel=1e-4, abs=1e-12), j
        assert C[4, j] == pytest.approx(-d("dSWA_deg"), rel=1e-4, abs=1e-12), j
        assert C[5, j] == pytest.approx(-s * d("dToe_deg"), rel=1e-4, abs=1e-12), j


def test_the_wheel_pose_has_the_real_spin_axis_as_its_y_axis():
    m = model()
    steps = list(iter_steps(m, load_sequence("steer").thinned(3)))
    for step in steps:
        r = solve(m, LoadCase(rack_mm=step.inputs["rack_mm"], loads=LoadCase.at_wheel(m, (0, 0, 4709)).loads))
        a = r.body_pose("knuckle")[1] @ a0_of(-2.0, 0.3)
        A = np.asarray(step.wheel_rotation)
        assert np.allclose(A[:, 1], a, atol=1e-9)  # spin axis (turned to +Y on a left wheel)
        assert np.allclose(A.T @ A, np.eye(3), atol=1e-12)
        assert abs(A[:, 0] @ [0, 0, 1.0]) < 0.05  # the heading stays near the ground plane


@pytest.mark.parametrize("extra, field, says", [
    (", static_camber_deg: -2, spin_axis: hub", "static_camber_deg", "either spin_axis"),
    (", spin_axis: top_ball", "spin_axis", "outboard of the wheel centre"),
    (", spin_axis: hub", "spin_axis", "at least 1 mm"),
    (", spin_axis: nowhere", "spin_axis", "unknown hardpoint"),
    (", static_camber_deg: 45", "static_camber_deg", "plausible"),
    (", static_toe_deg: '0.2'", "static_toe_deg", "static toe in deg"),
])
def test_bad_spin_axis_declarations_name_the_field(extra, field, says):
    with pytest.raises(ConfigError) as e:
        model_from_text(corner_text(extra), "mine.yaml")
    msg = str(e.value)
    assert "mine.yaml" in msg and f"wheel.{field}" in msg and says in msg, msg


def _gradients(m, seq_name):
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    seq = load_sequence(seq_name)
    steps = list(iter_steps(m, seq))
    rows = [row_of(s) for s in steps]
    return {k: v["value"] for k, v in summary_from_rows(rows, run_meta(m, seq))["gradients"].items()}, steps


def test_the_bundled_cambered_corner_has_the_figures_the_readme_gives():
    """README "A cambered wheel": the bundled corner with its spin axis, and the same corner read
    from the upright's Y axis (the declaration removed)."""
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "config" / "double_wishbone_cambered.yaml").read_text()
    decl = ",\n        static_camber_deg: -2.5, static_toe_deg: 0.15}"
    assert decl in text
    cambered = model_from_text(text, "double_wishbone_cambered.yaml")
    y_axis = model_from_text(text.replace(decl, "}"), "y_axis.yaml")
    assert cambered.wheel.static_angles_deg == pytest.approx((-2.5, 0.15), abs=1e-12)
    # the contact patch lies in the cambered wheel plane, on the ground (within 0.05 mm)
    cp = np.array(cambered.hardpoints["CP"]) - cambered.hardpoints["WC"]
    assert abs(cp @ np.array(cambered.wheel.spin_axis)) < 0.05
    got = {}
    for name, m in (("axis", cambered), ("y", y_axis)):
        gb, sb = _gradients(m, "bounce")
        gs, ss = _gradients(m, "steer")
        got[name] = (gb, gs, sb, ss)
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert "bump steer 23.71 deg/m (23.85 from the Y axis)" in readme
    assert "-0.4211 deg/mm (-0.4179)" in readme
    assert round(got["axis"][0]["bump_steer_deg_per_m"], 2) == 23.71
    assert round(got["y"][0]["bump_steer_deg_per_m"], 2) == 23.85
    assert round(got["axis"][1]["toe_per_rack_deg_per_mm"], 4) == -0.4211
    assert round(got["y"][1]["toe_per_rack_deg_per_mm"], 4) == -0.4179
    # with the spin axis, toe per rack is minus the steering gain exactly (one heading angle)
    assert got["axis"][1]["toe_per_rack_deg_per_mm"] == pytest.approx(-got["axis"][1]["steering_gain_deg_per_mm"],
                                                                      abs=1e-12)
    for k, seq_max in ((2, 0.068), (3, 0.197)):
        diff = max(abs(a.channels["dToe_deg"] - b.channels["dToe_deg"]) for a, b in zip(got["axis"][k], got["y"][k]))
        assert round(diff, 3) == seq_max
    assert "up to 0.068 deg of toe over the ±60 mm\nbounce and 0.197 deg over the ±30 mm steer" in readme


def test_the_recorded_wheel_pose_carries_the_real_spin_axis_and_exports_byte_for_byte(tmp_path):
    """A run of the corner written here: the ``wheel/pose`` quaternions in the MCAP bag (read with
    rosbags, an independent reader) give back ``toe_deg`` and ``camber_deg`` of results.csv from
    first principles, and the bag rebuilds results.csv and summary.json byte for byte."""
    import subprocess
    import sys

    from rosbags.highlevel import AnyReader

    from virtual_kc.kc.rows import read_csv
    from virtual_kc.apps.run import run_sequence
    run_dir = tmp_path / "run"
    run_sequence(load_sequence("steer").thinned(4), model=model(), out_dir=run_dir, rerun=None, progress=False,
                 plots=False)
    rows = read_csv(run_dir / "results.csv")
    quats = []
    with AnyReader([run_dir / "bag"]) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic == "/virtual_kc/wheel/pose":
                q = reader.deserialize(raw, conn.msgtype).pose.orientation
                quats.append((q.w, q.x, q.y, q.z))
    assert len(quats) == len(rows) > 5
    for (w, x, y, z), r in zip(quats, rows):
        # the rotation matrix's second column (the wheel frame's Y axis: the spin axis, turned to +Y)
        a = np.array([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])
        assert math.degrees(math.atan2(a[0], a[1])) == pytest.approx(float(r["toe_deg"]), abs=1e-9)
        assert math.degrees(math.asin(-a[2])) == pytest.approx(float(r["camber_deg"]), abs=1e-9)
    out = tmp_path / "exported"
    proc = subprocess.run([sys.executable, "-m", "virtual_kc.cli", "export", str(run_dir / "bag"), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for name in ("results.csv", "summary.json"):
        assert (out / name).read_bytes() == (run_dir / name).read_bytes(), name
