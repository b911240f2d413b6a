"""Gradients (kc/gradients.py) against independent finite differences of the solver.

Each bundled rig sequence is run through the real pipeline (iter_steps -> row_of -> the
least-squares fit of summary_from_rows); each gradient is then recomputed here by solving the
model directly at base +- delta (no sequence, no fit, the sign conventions written out again)
and the two must agree to 2 %. Also: the fit itself, the mirror symmetry of the sign conventions
(a right wheel reports what its mirrored left wheel reports) and the paper's Section 6
track-compliance sign inversion.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from virtual_kc import LoadCase, PointLoad, load_model, solve
from virtual_kc.analysis.line_fit import linear_fit
from virtual_kc.kc.gradients import CATALOGUE
from virtual_kc.kc.rows import row_of, summary_from_rows
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_text

FZ = 4709.0  # the static load the bundled force-controlled sequences hold
RIG_SEQUENCES = ("lateral", "longitudinal_braking", "longitudinal_traction", "aligning_torque", "steer", "bounce")


def run_gradients(model, name):
    seq = load_sequence(name)
    rows = [row_of(s) for s in iter_steps(model, seq)]
    assert all(r["converged"] == "true" for r in rows)
    return summary_from_rows(rows, run_meta(model, seq))["gradients"]


@pytest.fixture(scope="module")
def dw():
    return load_model("double_wishbone.yaml")


@pytest.fixture(scope="module")
def dw_gradients(dw):
    out = {}
    for name in RIG_SEQUENCES:
        out.update(run_gradients(dw, name))
    return out


# -- independent finite differences -------------------------------------------------------------
def channels(model, *, F_cp=(0.0, 0.0, FZ), M_Nmm=(0.0, 0.0, 0.0), F_wc=None, rack=0.0, travel=None):
    w = model.wheel
    loads = [PointLoad(w.carrier, w.contact_patch, tuple(F_cp), tuple(M_Nmm))]
    if F_wc is not None:
        loads.append(PointLoad(w.carrier, w.centre, tuple(F_wc), (0.0, 0.0, 0.0)))
    r = solve(model, LoadCase(loads=tuple(loads), rack_mm=rack, wheel_travel_mm=travel))
    assert r.converged, r.message
    return r.channels


def fd(model, name):
    """The gradient ``name`` by central differences, with its sign convention spelled out."""
    s = model.side_sign
    if name in ("lateral_steer", "lateral_camber", "lateral_compliance", "lateral_compliance_cp", "scrub_change"):
        d = 20.0  # N
        a, b = channels(model, F_cp=(0, d, FZ)), channels(model, F_cp=(0, -d, FZ))
        ch = {"lateral_steer": "dToe_deg", "lateral_camber": "dCamber_deg", "lateral_compliance": "dTrack_mm",
              "lateral_compliance_cp": "dTrack_cp_mm", "scrub_change": "scrub_radius_mm"}[name]
        return s * (a[ch] - b[ch]) / (2 * d) * 1000.0  # per kN of outward force
    if name in ("brake_steer", "longitudinal_compliance", "longitudinal_camber"):
        d = 20.0
        a, b = channels(model, F_cp=(d, 0, FZ)), channels(model, F_cp=(-d, 0, FZ))
        if name == "brake_steer":  # per kN of braking force (-Fx)
            return -(a["dToe_deg"] - b["dToe_deg"]) / (2 * d) * 1000.0
        ch = "dX_mm" if name == "longitudinal_compliance" else "dCamber_deg"
        return (a[ch] - b[ch]) / (2 * d) * 1000.0
    if name in ("traction_steer", "longitudinal_compliance@Fx_wc_N"):
        d = 20.0
        a, b = channels(model, F_wc=(d, 0, 0)), channels(model, F_wc=(-d, 0, 0))
        ch = "dToe_deg" if name == "traction_steer" else "dX_mm"
        return (a[ch] - b[ch]) / (2 * d) * 1000.0
    if name == "aligning_torque_steer":
        d = 2.0  # N*m
        a = channels(model, M_Nmm=(0, 0, s * d * 1000.0))
        b = channels(model, M_Nmm=(0, 0, -s * d * 1000.0))
        return -(a["dToe_deg"] - b["dToe_deg"]) / (2 * d) * 100.0  # steer with the moment, per 100 N*m
    if name == "toe_per_rack":
        d = 0.1  # mm
        a, b = channels(model, rack=s * d), channels(model, rack=-s * d)
        return (a["dToe_deg"] - b["dToe_deg"]) / (2 * d)
    if name == "steering_gain":  # ISO 8855 steer angle (positive left) per mm of rack travel along +Y
        d = 0.1
        a, b = channels(model, rack=d), channels(model, rack=-d)
        return (a["dSteer_deg"] - b["dSteer_deg"]) / (2 * d)
    d = 0.5  # mm of wheel travel (displacement control, no other load)
    a = channels(model, F_cp=(0, 0, 0), travel=d)
    b = channels(model, F_cp=(0, 0, 0), travel=-d)
    dz = a["dZ_mm"] - b["dZ_mm"]
    if name == "wheel_rate":
        return (a["pad_force_N"] - b["pad_force_N"]) / dz
    ch, sign = {"bump_steer": ("dToe_deg", 1), "camber_gain": ("dCamber_deg", 1), "wheel_recession": ("dX_mm", -1),
                "track_change": ("dTrack_mm", 1), "track_change_cp": ("dTrack_cp_mm", 1),
                "caster_change": ("caster_deg", 1), "kingpin_inclination_change": ("kingpin_inclination_deg", 1),
                "roll_centre_migration": ("roll_centre_height_mm", 1)}[name]
    return sign * (a[ch] - b[ch]) / dz * 1000.0  # per m of wheel-centre travel


EXPECTED = ("lateral_steer_deg_per_kN", "lateral_camber_deg_per_kN", "lateral_compliance_mm_per_kN",
            "brake_steer_deg_per_kN", "longitudinal_compliance_mm_per_kN", "longitudinal_camber_deg_per_kN",
            "traction_steer_deg_per_kN", "longitudinal_compliance_mm_per_kN@Fx_wc_N",
            "aligning_torque_steer_deg_per_100Nm", "toe_per_rack_deg_per_mm", "bump_steer_deg_per_m",
            "camber_gain_deg_per_m", "wheel_recession_mm_per_m", "track_change_mm_per_m", "wheel_rate_N_per_mm",
            "steering_gain_deg_per_mm", "track_change_cp_mm_per_m", "lateral_compliance_cp_mm_per_kN",
            "caster_change_deg_per_m", "kingpin_inclination_change_deg_per_m", "roll_centre_migration_mm_per_m",
            "scrub_change_mm_per_kN")


def _fd_name(key):
    return "longitudinal_compliance@Fx_wc_N" if key.endswith("@Fx_wc_N") else key.split("_deg_")[0].split("_mm_")[0] \
        .split("_N_per")[0]


@pytest.mark.parametrize("key", EXPECTED)
def test_gradient_matches_finite_differences(dw, dw_gradients, key):
    g = dw_gradients[key]
    assert g["status"] == "ok" and g["n_points"] >= 5, g
    ref = fd(dw, _fd_name(key))
    assert math.isfinite(ref) and abs(ref) > 1e-6
    assert g["value"] == pytest.approx(ref, rel=0.02), f"{key}: fit {g['value']:.6g}, finite differences {ref:.6g}"


def test_every_catalogue_gradient_is_covered():
    # the axle's roll gradients are checked against finite differences in tests/test_axle.py
    roll = {"roll_stiffness", "bar_roll_stiffness", "roll_steer", "roll_camber"}
    # the axle figures in tests/test_axle_figures.py, the ride rate in tests/test_tyre.py
    roll |= {"axle_roll_steer", "axle_lateral_steer", "axle_roll_camber_body", "axle_roll_camber_ground",
             "axle_roll_track_change", "ride_rate"}
    # a steering system's figures in tests/test_steering.py (closed forms on an axle written there)
    roll |= {"steering_ratio", "steering_compliance", "steering_lateral_steer", "rack_lateral_compliance"}
    assert {_fd_name(k).split("@")[0] for k in EXPECTED} | {"longitudinal_track"} | roll == set(CATALOGUE)


def test_gradients_report_unit_window_and_r2(dw_gradients):
    g = dw_gradients["lateral_steer_deg_per_kN"]
    assert g["unit"] == "deg/kN" and g["input"] == "Fy_N"
    assert g["window"] == {"input": "Fy_N", "unit": "N", "centre": 0.0, "half_width": 1000.0,
                           "from": -1000.0, "to": 1000.0}
    assert 0.999 < g["r2"] <= 1.0
    # loading and unloading points both in the window (-1000..1000 N every 500 N, up and down, + static)
    assert g["n_points"] == 11
    assert dw_gradients["wheel_rate_N_per_mm"]["unit"] == "N/mm"


def test_physical_signs_on_the_paper_model(dw_gradients):
    """Compliances are positive; the wheel pad pushes harder in bump."""
    assert dw_gradients["lateral_compliance_mm_per_kN"]["value"] > 0
    assert dw_gradients["longitudinal_compliance_mm_per_kN"]["value"] > 0
    assert dw_gradients["aligning_torque_steer_deg_per_100Nm"]["value"] > 0
    assert dw_gradients["wheel_rate_N_per_mm"]["value"] > 0


@pytest.mark.parametrize("name", ("lateral", "aligning_torque", "steer", "bounce", "longitudinal_braking"))
def test_mirrored_wheel_reports_the_same_gradients(name):
    """The sign conventions are side-independent: a right wheel that mirrors a left wheel reports
    the same gradients (rack travel, lateral force and yaw moment mirror with it)."""
    gl = run_gradients(load_model("macpherson.yaml"), name)
    gr = run_gradients(load_model("macpherson_right.yaml"), name)
    for k in gl:
        assert gr[k]["value"] == pytest.approx(gl[k]["value"], rel=1e-6, abs=1e-9), k


def test_linear_fit_and_r2():
    x = [-2.0, -1.0, 0.0, 1.0, 2.0]
    f = linear_fit(x, [3 + 0.5 * v for v in x])
    assert f["slope"] == pytest.approx(0.5) and f["intercept"] == pytest.approx(3.0) and f["r2"] == pytest.approx(1.0)
    y = [0.0, 1.0, 0.0, 1.0, 0.0]
    f = linear_fit(x, y)
    assert f["slope"] == pytest.approx(0.0, abs=1e-15) and f["r2"] == pytest.approx(0.0, abs=1e-12)
    assert linear_fit(x, [1.0] * 5)["r2"] is None  # no variation: R² undefined, not faked


def test_window_and_fixed_inputs_select_the_steps(dw):
    """Steps outside the window or off the base state (another rack travel) are not fitted."""
    seq = sequence_from_text("""
name: t
reports: [{name: lateral_steer, window: 500}]
base: {Fz_N: 4709}
phases:
  - {name: a, sweep: {Fy_N: {from: -1000, to: 1000, steps: 9}}}
  - {name: b, set: {rack_mm: 5}, sweep: {Fy_N: {from: -1000, to: 1000, steps: 9}}}
""")
    rows = [row_of(s) for s in iter_steps(dw, seq)]
    g = summary_from_rows(rows, run_meta(dw, seq))["gradients"]["lateral_steer_deg_per_kN"]
    assert g["n_points"] == 5 and g["x_range"] == [-500.0, 500.0]


def test_too_few_points_is_reported_not_faked(dw):
    seq = sequence_from_text("""
name: t
reports: [{name: lateral_steer, window: 100}]
phases: [{name: a, sweep: {Fy_N: {from: -1000, to: 1000, steps: 3}}}]
""")
    rows = [row_of(s) for s in iter_steps(dw, seq)]
    g = summary_from_rows(rows, run_meta(dw, seq))["gradients"]["lateral_steer_deg_per_kN"]
    assert g["value"] is None and "insufficient" in g["status"]


# -- the paper's Section 6 -------------------------------------------------------------------------
def _local_track_compliance(input_name, load_at):
    """Local d dTrack / d Fx (mm/kN) at Fx = -6.5 kN and +6.5 kN for K = 0.4 and 2.0, from a short
    version of the bundled sensitivity setup (nonlinear model, spring x 10^4, static load held)."""
    text = f"""
name: fig16
model: double_wishbone_nonlinear.yaml
parameters:
  K: {{bushing_scale: {{group: chassis, part: nonlinear}}}}
  spring_rate_scale: {{rod_rate_scale: {{rod: spring}}}}
base: {{Fz_N: 4709, spring_rate_scale: 10000}}
phases:
  - name: low
    load_at: {load_at}
    for_each: {{K: [0.4, 2.0]}}
    sweep: {{{input_name}: {{from: -7000, to: -6000, steps: 2}}}}
  - name: high
    load_at: {load_at}
    for_each: {{K: [0.4, 2.0]}}
    sweep: {{{input_name}: {{from: 6000, to: 7000, steps: 2}}}}
"""
    rows = [row_of(s) for s in iter_steps(None, sequence_from_text(text))]
    assert all(r["converged"] == "true" for r in rows)
    out = {}
    for i in range(0, len(rows), 2):
        a, b = rows[i], rows[i + 1]
        key = (a["phase"], float(a["K"]))
        out[key] = (float(b["dTrack_mm"]) - float(a["dTrack_mm"])) / (float(b[input_name]) - float(a[input_name])) * 1e3
    return out


def test_fig16_track_compliance_changes_sign_with_a_hub_force():
    """Fx at the wheel centre: the track compliance is positive at -6.5 kN and negative at +6.5 kN
    for every K (the sign inversion of Fig. 16), and K moves it (measured: +0.04 / +0.08 mm/kN
    at -6.5 kN for K 0.4 / 2.0, -0.06 at +6.5 kN)."""
    c = _local_track_compliance("Fx_wc_N", "centre")
    for K in (0.4, 2.0):
        assert c[("low", K)] > 0.02, c
        assert c[("high", K)] < -0.03, c
    assert c[("low", 2.0)] > 1.5 * c[("low", 0.4)]


def test_fig16_no_sign_inversion_with_a_ground_force():
    """Fx at the contact patch: the track compliance stays negative over the whole range (the
    brake-torque reaction dominates); only its size changes with K."""
    c = _local_track_compliance("Fx_N", "contact_patch")
    assert all(v < -0.02 for v in c.values()), c
    assert abs(c[("low", 2.0)]) < abs(c[("low", 0.4)])
