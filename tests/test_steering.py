"""Issue 30, item 1: the steering system (docs/steering.md), on an axle written here.

The axle ("kp axle"): each upright turns about a vertical kingpin (a bushing rigid in translation
and about X and Y, free about Z) and is steered by a trackrod along Y to a steering arm 150 mm
ahead of the kingpin; the contact patch trails the kingpin by 30 mm. The trackrods end on the
rack, which slides in a housing on two mounts. So every figure has a closed form: a parallel
aligning torque Mz at each patch puts Mz / a into each trackrod and 2 Mz / a on the rack, which
moves by that over the gear's rate in series with the two mounts' axial rates.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from virtual_kc import LoadCase, solve
from virtual_kc.apps.run import run_sequence
from virtual_kc.errors import ConfigError
from virtual_kc.kc.rows import read_csv
from virtual_kc.kc.sequence_file import sequence_from_text
from virtual_kc.model.equations import evaluate
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc.solver import kernel
from virtual_kc.solver.loads import to_action, wheel_load
from virtual_kc.resources import bundled_names

ARM_mm = 150.0  # steering arm: the trackrod's outer joint ahead of the kingpin
TRAIL_mm = 30.0  # the contact patch behind the kingpin
K_TR = 2000.0  # trackrod axial rate, N/mm
K_MOUNT_Y = 500.0  # each housing mount along the rack, N/mm
C = 50.0  # mm of rack per pinion revolution
K_TB = 2.0  # N*m/deg
K_COL = 20.0  # N*m/deg

STEERING = f"""
steering:
  pinion: pin
  housing_mounts: [mount_L, mount_R]
  housing_stiffness: {{x: 20000, y: {K_MOUNT_Y}, z: 20000, rx: 1.0e6, ry: 1.0e6, rz: 1.0e6}}
  c_factor_mm_per_rev: {C}
  torsion_bar_Nm_per_deg: {K_TB}
  column_Nm_per_deg: {K_COL}
"""

AXLE = f"""
name: kp_axle
units: {{length: mm, force: N, moment: N*mm, angle: deg}}
hardpoints:
  kp_L: [0, 700, 300]
  hub_L: [0, 750, 300]
  patch_L: [-{TRAIL_mm}, 750, 0]
  arm_L: [{ARM_mm}, 700, 300]
  inner_L: [{ARM_mm}, 300, 300]
  kp_R: [0, -700, 300]
  hub_R: [0, -750, 300]
  patch_R: [-{TRAIL_mm}, -750, 0]
  arm_R: [{ARM_mm}, -700, 300]
  inner_R: [{ARM_mm}, -300, 300]
  pin: [{ARM_mm}, 0, 300]
  mount_L: [{ARM_mm}, 200, 300]
  mount_R: [{ARM_mm}, -200, 300]
bushing_types:
  kingpin: {{x: 1.0e7, y: 1.0e7, z: 1.0e7, rx: 1.0e9, ry: 1.0e9, rz: 0}}
  joint: {{x: 1.0e7, y: 1.0e7, z: 1.0e7, rx: 100, ry: 100, rz: 100}}
bodies:
  knuckle_L: {{points: [kp_L, hub_L, patch_L, arm_L], reference: kp_L}}
  knuckle_R: {{points: [kp_R, hub_R, patch_R, arm_R], reference: kp_R}}
spring_rods:
  tie_L: {{role: trackrod, ends: [inner_L, arm_L], axial: {K_TR}}}
  tie_R: {{role: trackrod, ends: [inner_R, arm_R], axial: {K_TR}}}
bushings:
  kp_L: {{connects: [chassis, knuckle_L], at: kp_L, stiffness: kingpin}}
  kp_R: {{connects: [chassis, knuckle_R], at: kp_R, stiffness: kingpin}}
  tie_in_L: {{connects: [rack, tie_L], at: inner_L, stiffness: joint}}
  tie_in_R: {{connects: [rack, tie_R], at: inner_R, stiffness: joint}}
  tie_out_L: {{connects: [tie_L, knuckle_L], at: arm_L, stiffness: joint}}
  tie_out_R: {{connects: [tie_R, knuckle_R], at: arm_R, stiffness: joint}}
rack: {{axis: [0, 1, 0]}}
wheels:
  wl: {{carrier: knuckle_L, centre: hub_L, contact_patch: patch_L, side: left}}
  wr: {{carrier: knuckle_R, centre: hub_R, contact_patch: patch_R, side: right}}
"""


def _model(steering: str = STEERING, **replace):
    text = AXLE + steering
    for old, new in replace.items():
        text = text.replace(old, new)
    return model_from_text(text, "kp_axle.yaml")


def _k_series_Nmm_per_deg(k_tb=K_TB, k_col=K_COL):
    return 1000.0 / (1.0 / k_tb + (1.0 / k_col if k_col else 0.0))


def _k_gear(k_tb=K_TB, k_col=K_COL, c=C):
    return _k_series_Nmm_per_deg(k_tb, k_col) * 360.0 * 2.0 * math.pi / c ** 2


def _loads(m, fy=(0.0, 0.0), mz=(0.0, 0.0), **kw):
    return LoadCase(loads=tuple(wheel_load(w, (0.0, fy[k], 0.0), (0.0, 0.0, mz[k])) for k, w in enumerate(m.wheels)),
                    preload_factor=0.0, **kw)


@pytest.fixture(scope="module")
def axle():
    return _model()


def test_the_steering_block_makes_a_rack_body_in_a_housing(axle):
    st = axle.steering
    assert (st.housing, st.rack, st.gear_bushing) == ("steering_housing", "steering_rack", "steering_gear")
    assert {axle.bushing(n).side_a for n in ("tie_in_L", "tie_in_R")} == {"steering_rack"}
    assert axle.n_unknowns == 6 * 6 + 2  # 2 knuckles, 2 trackrods, housing and rack; 2 axial unknowns
    assert st.gear_rate_N_per_mm == pytest.approx(_k_gear(), rel=1e-12)
    L = axle.layout
    k = [b.name for b in axle.bushings].index("steering_gear")
    expected = np.zeros((len(axle.bushings), 6))
    expected[k, 1] = 1.0  # the gear's local y is the rack axis
    assert L.has_shift and np.array_equal(L.bushing_shift, expected)


def test_rack_travel_under_parallel_aligning_torque_is_the_closed_form(axle):
    """2 Mz / a on the rack: it slides by that over k_gear in series with 2 k_mount; each knuckle
    steers by (rack travel + trackrod stretch) / a; the gear's force, torque and twists follow."""
    mz = 40e3  # N*mm at each contact patch, +Z (steers both wheels to the left)
    res = solve(axle, _loads(axle, mz=(mz, mz)))
    assert res.converged
    ch = res.channels
    F = mz / ARM_mm  # trackrod force, N
    F_rack = 2.0 * F
    rel = F_rack / _k_gear()
    housing = F_rack / (2.0 * K_MOUNT_Y)
    assert ch["steering.rack_travel_rel_mm"] == pytest.approx(rel, rel=2e-3)
    assert ch["steering.housing_travel_mm"] == pytest.approx(housing, rel=2e-3)
    assert ch["steering.rack_travel_mm"] == pytest.approx(rel + housing, rel=2e-3)
    assert ch["rack_force_N"] == pytest.approx(F_rack, rel=2e-3)  # the trackrods push the rack along +Y
    T_Nmm = -F_rack * C / (2.0 * math.pi)  # the pinion holds the rack back: the torque at the held wheel
    assert ch["steering.wheel_torque_Nm"] == pytest.approx(T_Nmm / 1000.0, rel=2e-3)
    assert ch["steering.torsion_bar_twist_deg"] == pytest.approx(T_Nmm / (1000.0 * K_TB), rel=2e-3)
    assert ch["steering.column_twist_deg"] == pytest.approx(T_Nmm / (1000.0 * K_COL), rel=2e-3)
    steer = math.degrees((rel + housing + F / K_TR) / ARM_mm)
    for w in ("wl", "wr"):
        assert ch[f"{w}.dSteer_deg"] == pytest.approx(steer, rel=2e-3)
    assert ch["steering.road_wheel_angle_deg"] == pytest.approx(steer, rel=2e-3)
    # the rack's share: its travel times the kinematic steer per mm of rack, 1 / a rad/mm
    assert ch["steering.rack_steer_deg"] == pytest.approx(math.degrees((rel + housing) / ARM_mm), rel=2e-3)


def test_the_steering_channels_are_the_listed_ones(axle):
    """What a study may ask for (Equilibrium.steering_channel_names) is what a step reports."""
    from virtual_kc.solver.result import Equilibrium
    ch = solve(axle, _loads(axle, mz=(1e3, 1e3))).kc_channels
    assert {k for k in ch if k.startswith("steering.")} == set(Equilibrium.steering_channel_names(axle))
    assert Equilibrium.steering_channel_names(_model("")) == []


def test_global_equilibrium_with_the_steering_system(axle):
    """The chassis reactions (corner bushings and housing mounts) balance the applied loads."""
    res = solve(axle, _loads(axle, fy=(1500.0, -700.0), mz=(30e3, 10e3), rack_mm=2.0))
    assert res.converged
    assert res.equilibrium_error() < 1e-9
    assert np.allclose(res.chassis_load, res.applied_load, rtol=0, atol=1e-6 * 1500.0 * 1000.0)


def test_mirror_symmetry_parallel_and_opposed(axle):
    """The mirror image of parallel moments (+Mz, +Mz) is (-Mz, -Mz) with the wheels swapped: the
    steer and the rack travel change sign. Opposed moments (+Mz, -Mz) are their own mirror image:
    the wheels steer mirror-wise and the rack stays where it is (the trackrods' forces on it cancel)."""
    par = solve(axle, _loads(axle, mz=(30e3, 30e3))).channels
    mir = solve(axle, _loads(axle, mz=(-30e3, -30e3))).channels
    assert par["wl.dSteer_deg"] == pytest.approx(-mir["wr.dSteer_deg"], rel=1e-9)
    assert par["wr.dSteer_deg"] == pytest.approx(-mir["wl.dSteer_deg"], rel=1e-9)
    assert par["steering.rack_travel_mm"] == pytest.approx(-mir["steering.rack_travel_mm"], rel=1e-9)
    assert par["wl.dSteer_deg"] == pytest.approx(par["wr.dSteer_deg"], rel=1e-3)  # alike to first order
    opp = solve(axle, _loads(axle, mz=(30e3, -30e3))).channels
    assert opp["wl.dSteer_deg"] == pytest.approx(-opp["wr.dSteer_deg"], rel=1e-9)
    assert abs(opp["steering.rack_travel_mm"]) < 1e-9
    assert abs(opp["rack_force_N"]) < 1e-6
    assert opp["wl.dToe_deg"] == pytest.approx(opp["wr.dToe_deg"], rel=1e-9)


def _lateral_steer(m, parallel: bool):
    """Toe-in per outward kN of the left wheel, +-1 kN lateral at both patches."""
    toe = []
    for f in (1000.0, -1000.0):
        fy = (f, f) if parallel else (f, -f)
        res = solve(m, _loads(m, fy=fy))
        assert res.converged
        toe.append(res.channels["wl.dToe_deg"])
    return (toe[0] - toe[1]) / 2.0


def test_parallel_and_opposed_lateral_steer_differ_by_the_steering_compliance():
    """The patch trails the kingpin: each kN of lateral force is TRAIL kN*mm about the kingpin. In
    parallel the rack takes 2 TRAIL F / a and moves; in opposed it does not. The difference of the
    left wheel's toe per kN is the rack's travel over the arm; it vanishes as the torsion bar, the
    column and the mounts stiffen (and then equals the prescribed rack's)."""
    diffs = []
    for scale in (1.0, 10.0, 1000.0):
        m = _model(STEERING.replace(f"torsion_bar_Nm_per_deg: {K_TB}", f"torsion_bar_Nm_per_deg: {K_TB * scale}")
                   .replace(f"column_Nm_per_deg: {K_COL}", f"column_Nm_per_deg: {K_COL * scale}")
                   .replace(f"y: {K_MOUNT_Y},", f"y: {K_MOUNT_Y * scale},"))
        d = _lateral_steer(m, True) - _lateral_steer(m, False)
        F_rack = 2.0 * TRAIL_mm * 1000.0 / ARM_mm
        s = F_rack * (1.0 / _k_gear(K_TB * scale, K_COL * scale) + 1.0 / (2.0 * K_MOUNT_Y * scale))
        # +Y on both patches, behind the kingpins, turns both knuckles clockwise (steer right): both
        # trackrods push the rack the same way, it moves by s and the left wheel toes in s / a more
        assert d == pytest.approx(math.degrees(s / ARM_mm), rel=5e-3)
        diffs.append(d)
    assert diffs[0] > 5.0 * diffs[1] > 50.0 * diffs[2]
    rigid = _model("")  # no steering: the prescribed rack
    assert _lateral_steer(rigid, True) == pytest.approx(_lateral_steer(rigid, False), rel=1e-9)


def test_a_stiff_steering_system_is_the_prescribed_rack():
    """Limit: torsion bar, column and mounts 1e5 times stiffer give the prescribed rack's toe and
    steer under a rack travel and parallel moments, within the residual compliance."""
    stiff = _model(STEERING.replace(f"torsion_bar_Nm_per_deg: {K_TB}", "torsion_bar_Nm_per_deg: 2.0e5")
                   .replace(f"column_Nm_per_deg: {K_COL}", "column_Nm_per_deg: 2.0e5")
                   .replace(f"y: {K_MOUNT_Y},", "y: 1.0e8,").replace("x: 20000", "x: 1.0e8")
                   .replace("z: 20000", "z: 1.0e8"))
    rigid = _model("")
    for load in (dict(rack_mm=4.0), dict(mz=(20e3, 20e3)), dict(mz=(20e3, 20e3), rack_mm=-3.0)):
        a = solve(stiff, _loads(stiff, **load)).channels
        b = solve(rigid, _loads(rigid, **load)).channels
        for w in ("wl", "wr"):
            assert a[f"{w}.dSteer_deg"] == pytest.approx(b[f"{w}.dSteer_deg"], rel=1e-3, abs=1e-6)
            assert a[f"{w}.dToe_deg"] == pytest.approx(b[f"{w}.dToe_deg"], rel=1e-3, abs=1e-6)
        assert a["rack_force_N"] == pytest.approx(b["rack_force_N"], rel=1e-3, abs=1e-6)


def test_power_assist_adds_its_slope_to_the_gear_rate():
    """A linear boost of b N per N*m of torsion-bar torque: the rack pushes back with
    k_gear + b k_series (360 / c) / 1000 per mm of its lag (the torque per mm of lag)."""
    b = 400.0
    m = _model(STEERING + "  boost: {type: polynomial, coefficients: [%g]}\n" % b)
    mz = 40e3
    ch = solve(m, _loads(m, mz=(mz, mz))).channels
    rate = _k_gear() + b * _k_series_Nmm_per_deg() * 360.0 / C / 1000.0
    assert ch["steering.rack_travel_rel_mm"] == pytest.approx(2.0 * mz / ARM_mm / rate, rel=2e-3)
    T = ch["steering.wheel_torque_Nm"]
    assert ch["steering.assist_force_N"] == pytest.approx(b * T, rel=1e-12)


def test_overall_ratio_is_the_c_factor_over_the_steering_arm(tmp_path):
    """Unloaded, the wheel held: the ratio is (360 / c) deg of steering wheel per mm of rack over
    the 1 / a rad of road-wheel steer per mm, i.e. 2 pi a / c, from a swa_deg sweep's fit."""
    m = _model()
    seq = sequence_from_text("""
name: my_swa
requires: {left_right_wheels: true}
reports: [steering_ratio]
base: {preload_factor: 0}
phases:
  - name: turn
    sweep: {swa_deg: {from: -20, to: 20, steps: 9}}
""")
    out = run_sequence(seq, model=m, out_dir=tmp_path / "r", mcap=False, rerun=None, progress=False, plots=False)
    assert out.exit_code == 0
    g = json.loads((tmp_path / "r" / "summary.json").read_text())["gradients"]
    ratio = 2.0 * math.pi * ARM_mm / C
    assert g["steering_ratio_deg_per_deg"]["value"] == pytest.approx(ratio, rel=2e-3)
    rows = read_csv(tmp_path / "r" / "results.csv")
    for r in rows:
        assert float(r["steering.wheel_angle_deg"]) == pytest.approx(float(r["swa_deg"]), rel=1e-12, abs=1e-12)


def test_parallel_tests_report_the_steering_figures(axle, tmp_path):
    """lateral_parallel and aligning_torque_parallel on the axle written here: the rack travel per kN
    and the steering system's share of the lateral steer are the closed forms (the patch trails the
    kingpin by TRAIL: 2 TRAIL F / a on the rack); steering_compliance is the mean road-wheel steer per
    100 N*m, (rack travel + trackrod stretch) / a; lateral_opposed reports none of them."""
    k_rack = 1.0 / (1.0 / _k_gear() + 1.0 / (2.0 * K_MOUNT_Y))
    g = {}
    for name in ("lateral_parallel", "aligning_torque_parallel", "lateral_opposed"):
        out = run_sequence(name, model=axle, out_dir=tmp_path / name, mcap=False, rerun=None, progress=False,
                           plots=False)
        assert out.exit_code == 0
        g[name] = json.loads((tmp_path / name / "summary.json").read_text())["gradients"]
    lat = g["lateral_parallel"]
    s = 2.0 * TRAIL_mm * 1000.0 / ARM_mm / k_rack  # mm of rack per kN at each patch
    assert lat["rack_lateral_compliance_mm_per_kN"]["value"] == pytest.approx(-s, rel=5e-3)  # +Y steers right
    assert lat["steering_lateral_steer_deg_per_kN"]["value"] == pytest.approx(math.degrees(s / ARM_mm), rel=5e-3)
    assert lat["steering_lateral_steer_deg_per_kN"]["value"] < lat["axle_lateral_steer_deg_per_kN"]["value"]
    at = g["aligning_torque_parallel"]["steering_compliance_deg_per_100Nm"]["value"]
    F = 100e3 / ARM_mm
    assert at == pytest.approx(math.degrees((2.0 * F / k_rack + F / K_TR) / ARM_mm), rel=5e-3)
    assert not {k for k in g["lateral_opposed"] if "steering" in k or "rack" in k}
    # the per-wheel lateral steer of the two tests differ by the rack's share
    d = lat["wl.lateral_steer_deg_per_kN"]["value"] - g["lateral_opposed"]["wl.lateral_steer_deg_per_kN"]["value"]
    assert d == pytest.approx(math.degrees(s / ARM_mm), rel=5e-3)


def test_numpy_and_compiled_residuals_agree_with_a_commanded_travel(axle):
    """The gear's offset is in both the numpy reference and the compiled kernel (and its Jacobian)."""
    rng = np.random.default_rng(3)
    U = 1e-3 * rng.standard_normal(axle.n_unknowns)
    act = to_action(axle, _loads(axle, mz=(10e3, -5e3), rack_mm=3.5))
    f_np = evaluate(axle, U[None, :], act)[0]
    f_k = kernel.residual(axle, U, act)
    assert np.allclose(f_np, f_k, rtol=1e-10, atol=1e-8)
    J_k = kernel.jacobian(axle, U, act)[1]
    Uc = U.astype(complex)[None, :] + 1j * 1e-30 * np.eye(len(U))
    J_np = (evaluate(axle, Uc, act).imag / 1e-30).T
    assert np.allclose(J_np, J_k, rtol=1e-8, atol=1e-6 * np.abs(J_np).max())


def test_models_without_steering_have_no_offset():
    for name in bundled_names("config"):
        m = load_model(name)
        assert m.layout.has_shift == (m.steering is not None)
        if m.steering is None:
            assert not m.layout.bushing_shift.any()


def test_bundled_steering_axle_parallel_opposed_and_ratio():
    """The bundled axle (config/double_wishbone_axle_steering.yaml): about 16:1 on centre
    kinematically, and a parallel lateral load moves the rack while an opposed one does not."""
    m = load_model("double_wishbone_axle_steering.yaml")
    assert m.steering is not None and m.steering.gear_rate_N_per_mm == pytest.approx(
        1000.0 / (1 / 2.0 + 1 / 25.0) * 360.0 * 2.0 * math.pi / 54.0 ** 2, rel=1e-12)
    par = solve(m, LoadCase(loads=tuple(wheel_load(w, (0.0, 1000.0, 4709.0)) for w in m.wheels)))
    opp = solve(m, LoadCase(loads=tuple(wheel_load(w, (0.0, 1000.0 * w.side_sign, 4709.0)) for w in m.wheels)))
    static = solve(m, LoadCase(loads=tuple(wheel_load(w, (0.0, 0.0, 4709.0)) for w in m.wheels)))
    moved = lambda r: r.channels["steering.rack_travel_mm"] - static.channels["steering.rack_travel_mm"]  # noqa: E731
    assert abs(moved(par)) > 0.5 and abs(moved(opp)) < 1e-3 * abs(moved(par))
    assert par.equilibrium_error() < 1e-9


K_KP = 2.0e5  # N*mm/deg: a kingpin that resists steer, so that the free wheel is not a mechanism


def test_free_wheel_closed_forms():
    """The rig's free-wheel mode (with_steering_free): the gear's rate is gone and the torque at the
    wheel is prescribed. With no torque, parallel moments turn the knuckles against their kingpins
    alone (the trackrods carry nothing, the rack follows): Mz / k_kp each. A torque T pushes the
    rack with F = T 2 pi / c, each trackrod with F / 2: the knuckles turn by F a / (2 k_kp); the
    wheel turns by the pinion's angle (360 / c) (rack travel relative to the housing) plus T / k_series."""
    m = _model(**{"rz: 0}": f"rz: {K_KP}}}"}).with_steering_free()
    assert m.steering.free and m.bushing("steering_gear").curves[1](1.0) == 0.0
    mz = 20e3
    ch = solve(m, _loads(m, mz=(mz, mz))).channels
    for w in ("wl", "wr"):
        assert ch[f"{w}.dSteer_deg"] == pytest.approx(mz / K_KP, rel=2e-3)
    assert ch["steering.rack_travel_mm"] == pytest.approx(ARM_mm * math.radians(mz / K_KP), rel=2e-3)
    assert abs(ch["rack_force_N"]) < 1e-6 and ch["steering.wheel_torque_Nm"] == 0.0
    T = 5.0
    res = solve(m, _loads(m, steering_wheel_torque_Nm=T))
    assert res.converged  # the applied loads are an internal pair: compare the reactions absolutely
    assert np.allclose(res.chassis_load[:3], res.applied_load[:3], atol=1e-3)
    assert np.allclose(res.chassis_load[3:], res.applied_load[3:], atol=1.0)
    ch = res.channels
    F = 1000.0 * T * 2.0 * math.pi / C
    steer = F / 2.0 * ARM_mm / K_KP
    for w in ("wl", "wr"):
        assert ch[f"{w}.dSteer_deg"] == pytest.approx(steer, rel=2e-3)
    assert ch["rack_force_N"] == pytest.approx(-F, rel=1e-9)  # the trackrods hold the pinion's push
    housing = -F / (2.0 * K_MOUNT_Y)
    assert ch["steering.housing_travel_mm"] == pytest.approx(housing, rel=2e-3)
    rack = ARM_mm * math.radians(steer) + F / 2.0 / K_TR
    assert ch["steering.rack_travel_mm"] == pytest.approx(rack, rel=2e-3)
    swa = 360.0 / C * (rack - housing) + 1000.0 * T / _k_series_Nmm_per_deg()
    assert ch["steering.wheel_angle_deg"] == pytest.approx(swa, rel=2e-3)
    assert ch["steering.torsion_bar_twist_deg"] == pytest.approx(T / K_TB, rel=1e-12)


def test_a_sequence_with_swt_runs_the_wheel_free(tmp_path):
    """swt_Nm in a sequence: the free-wheel mode for the whole run. With the wheel free a parallel
    lateral load meets no rack stiffness (the trackrods carry nothing: the kingpins alone, TRAIL
    per kN over k_kp); an opposed one leaves the rack where it is, free or held, so it steers as
    the held wheel's opposed test does."""
    m = _model(**{"rz: 0}": f"rz: {K_KP}}}"})
    g = {}
    for name, sweep in (("par", "Fy_N: {from: -1000, to: 1000, steps: 5}"),
                        ("opp", "left.Fy_N: {from: -1000, to: 1000, steps: 5}\n      "
                                "right.Fy_N: {from: 1000, to: -1000, steps: 5}")):
        seq = sequence_from_text(f"""
name: free_{name}
requires: {{left_right_wheels: true, steering_system: true}}
reports: [lateral_steer]
base: {{preload_factor: 0, swt_Nm: 0}}
phases:
  - name: lateral
    sweep:
      {sweep}
""")
        out = run_sequence(seq, model=m, out_dir=tmp_path / name, mcap=False, rerun=None, progress=False,
                           plots=False)
        assert out.exit_code == 0
        g[name] = json.loads((tmp_path / name / "summary.json").read_text())["gradients"]
    toe = math.degrees(math.radians(TRAIL_mm * 1000.0 / K_KP))  # deg of toe-in per outward kN
    assert g["par"]["wl.lateral_steer_deg_per_kN"]["value"] == pytest.approx(toe, rel=5e-3)
    # opposed: the rack stays whether the wheel is free or held (the trackrods' forces on it cancel)
    held = _lateral_steer(m, False)
    assert g["opp"]["wl.lateral_steer_deg_per_kN"]["value"] == pytest.approx(held, rel=1e-3)
    assert held < 0.5 * toe
    bad = sequence_from_text("""
name: both
base: {swt_Nm: 1}
phases:
  - name: turn
    sweep: {swa_deg: {from: -20, to: 20, steps: 3}}
""")
    with pytest.raises(ConfigError, match="held and free"):
        bad.check_model(m)


def test_bad_steering_input_names_the_field():
    with pytest.raises(ConfigError, match="steering.c_factor_mm_per_rev"):
        _model(STEERING.replace(f"c_factor_mm_per_rev: {C}", "c_factor_mm_per_rev: -3"))
    with pytest.raises(ConfigError, match="no bushing connected to the rack"):
        _model(**{"[rack, tie_L]": "[chassis, tie_L]", "[rack, tie_R]": "[chassis, tie_R]"})
    with pytest.raises(ConfigError, match="steering.housing_mounts"):
        _model(STEERING.replace("[mount_L, mount_R]", "[mount_L, nowhere]"))
    seq = sequence_from_text("""
name: swa_on_a_plain_rack
phases:
  - name: turn
    sweep: {swa_deg: {from: -20, to: 20, steps: 3}}
""")
    with pytest.raises(ConfigError, match="no steering system"):
        seq.check_model(_model(""))
    free = sequence_from_text("""
name: swt_on_a_plain_rack
base: {swt_Nm: 0}
phases:
  - name: push
    sweep: {Fy_N: {from: -20, to: 20, steps: 3}}
""")
    with pytest.raises(ConfigError, match="swt_Nm: found a steering-wheel torque"):
        free.check_model(_model(""))
    corner = load_model("double_wishbone.yaml")
    with pytest.raises(ConfigError, match="steering: found a steering system in a single-corner file"):
        model_from_text(corner.source_text + STEERING.replace("pin", "TRc").replace("mount_L", "UAFc")
                        .replace("mount_R", "UARc"), "corner.yaml")


def test_the_live_rig_takes_a_steering_wheel_angle(axle):
    """A live command input/swa_deg on a steering model is the commanded rack travel swa c / 360;
    a model without steering (and the free-wheel torque, a whole-run mode) offer no such command."""
    from virtual_kc.kc.live import command_names, solve_commands
    assert "input/swa_deg" in command_names(axle) and "input/swt_Nm" not in command_names(axle)
    assert "input/swa_deg" not in command_names(_model(""))
    rec = list(solve_commands(axle, [(["input/swa_deg", "input/Mz_Nm"], [36.0, 20.0])]))[-1]
    ref = solve(axle, _loads(axle, mz=(20e3, 20e3), rack_mm=36.0 * C / 360.0)).channels
    assert rec.converged and rec.channels["steering.wheel_angle_deg"] == pytest.approx(36.0, rel=1e-12)
    assert rec.channels["steering.rack_travel_mm"] == pytest.approx(ref["steering.rack_travel_mm"], rel=1e-9)
