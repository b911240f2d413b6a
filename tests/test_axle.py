"""Axle models (issue 13): two corners, an anti-roll bar, the physics that ties them.

Every test here asserts physics: a detached bar gives back the single corners, a mirrored axle
under mirrored loads is mirror-symmetric, parallel bounce does not twist the bar, the bar's roll
wheel rate equals the hand formula on a rigid variant, global equilibrium, reciprocity.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.analysis.compliance import wheel_compliance_matrix
from virtual_kc.model.loading import model_from_text
from virtual_kc.solver.loads import wheel_load

CONFIG = Path(__file__).resolve().parents[1] / "config"
AXLE = CONFIG / "double_wishbone_axle.yaml"
WHEEL_KEYS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")


def _axle_variant(old: str, new: str, path: Path = AXLE):
    text = path.read_text()
    assert old in text
    return model_from_text(text.replace(old, new), str(path))  # corner files resolve next to it


def _static(model, fy=(0.0, 0.0), fz=4709.0, mz=(0.0, 0.0), **kw):
    return LoadCase(loads=tuple(wheel_load(w, (0.0, fy[k], fz), (0.0, 0.0, mz[k]))
                                for k, w in enumerate(model.wheels)), **kw)


@pytest.fixture(scope="module")
def axle():
    return load_model(AXLE)


def test_axle_structure(axle):
    assert [w.name for w in axle.wheels] == ["front_left", "front_right"]
    assert [w.side for w in axle.wheels] == ["left", "right"]
    assert axle.n_unknowns == 90
    bar = axle.anti_roll_bars[0]
    assert bar.rate_Nmm_per_deg == pytest.approx(20e3)
    # the right corner is the left one's mirror image
    for k, v in load_model(CONFIG / "double_wishbone.yaml").hardpoints.items():
        assert np.array_equal(axle.hardpoints[k + "_L"], v)
        assert np.array_equal(axle.hardpoints[k + "_R"], v * [1, -1, 1])
    assert axle.element_wheel["upright_R"] == "front_right" and axle.element_wheel["front_bar_torsion"] == ""


def test_mirror_of_a_corner_is_its_right_hand_file():
    """model.mirrored() of macpherson.yaml solves exactly as the hand-written macpherson_right.yaml."""
    left = load_model(CONFIG / "macpherson.yaml")
    right = load_model(CONFIG / "macpherson_right.yaml")
    m = left.mirrored()
    for mod in (m, right):
        assert mod.side == "right"
    lc = lambda mod: LoadCase.at_wheel(mod, force_N=(-1500, 2500, 4500), moment_Nmm=(0, 0, -80e3), rack_mm=7)  # noqa
    a, b = solve(m, lc(m)), solve(right, lc(right))
    assert a.converged and b.converged
    for k in WHEEL_KEYS:
        assert a.channels[k] == pytest.approx(b.channels[k], abs=1e-9)


def test_detached_bar_gives_the_single_corners():
    """Bar rate 0: each wheel of the axle is its corner alone (the right one: the mirrored corner), 1e-9."""
    axle0 = _axle_variant("rate_Nm_per_deg: 20", "rate_Nm_per_deg: 0")
    left = load_model(CONFIG / "double_wishbone.yaml")
    right = left.mirrored()
    loads = dict(fy=(-3000.0, -2200.0), mz=(40e3, -25e3))
    r = solve(axle0, _static(axle0, **loads), )
    assert r.converged
    rl = solve(left, LoadCase.at_wheel(left, force_N=(0, -3000, 4709), moment_Nmm=(0, 0, 40e3)))
    rr = solve(right, LoadCase.at_wheel(right, force_N=(0, -2200, 4709), moment_Nmm=(0, 0, -25e3)))
    for wheel, single in (("front_left", rl), ("front_right", rr)):
        for k in WHEEL_KEYS:
            assert r.channels[f"{wheel}.{k}"] == pytest.approx(single.channels[k], abs=1e-9), (wheel, k)
    assert abs(r.channels["front_bar.torque_Nm"]) < 1e-9


def test_mirrored_loads_give_mirrored_answers(axle):
    """Fy mirrored, Mz mirrored: equal camber, toe, SWA, dX, dZ; opposite dY."""
    r = solve(axle, _static(axle, fy=(-3000.0, 3000.0), mz=(50e3, -50e3)))
    assert r.converged
    ch = r.channels
    for k in ("dCamber_deg", "dToe_deg", "dSWA_deg", "dX_mm", "dZ_mm"):
        assert ch[f"front_left.{k}"] == pytest.approx(ch[f"front_right.{k}"], abs=1e-9), k
    assert ch["front_left.dY_mm"] == pytest.approx(-ch["front_right.dY_mm"], abs=1e-9)
    assert abs(ch["front_left.dToe_deg"]) > 1e-3  # the loads did something


def test_parallel_bounce_does_not_twist_the_bar(axle):
    r = solve(axle, _static(axle, wheel_travel_mm={"front_left": 25.0, "front_right": 25.0}))
    assert r.converged
    assert abs(r.channels["front_bar.twist_deg"]) < 1e-9
    assert abs(r.channels["front_bar.torque_Nm"]) < 1e-6
    roll = solve(axle, _static(axle, wheel_travel_mm={"front_left": 25.0, "front_right": -25.0}))
    assert roll.channels["front_bar.twist_deg"] > 1.0  # it does in roll


def test_global_equilibrium_of_the_axle(axle):
    r = solve(axle, _static(axle, fy=(-4000.0, -3000.0), mz=(60e3, 20e3), rack_mm=5.0,
                            wheel_travel_mm={"front_left": 30.0, "front_right": -10.0}))
    assert r.converged
    assert r.equilibrium_error() < 1e-9
    # what goes into the chassis balances what the pads and the loads put in
    assert np.allclose(r.chassis_load, r.applied_load, rtol=0, atol=1e-6 * np.abs(r.applied_load).max())


def test_reciprocity_of_the_axle_compliance(axle):
    """The linear model's 12 x 12 wheel-centre compliance at design is symmetric (rotations in rad)."""
    r = solve(axle, LoadCase.zero())
    C = wheel_compliance_matrix(r, rack=True)
    assert C.shape == (12, 13)
    S = C[:, :12].copy()
    for k in (3, 4, 5, 9, 10, 11):
        S[k, :] *= np.pi / 180.0  # deg -> rad: rotations are the work conjugates of the moments
    assert np.abs(S - S.T).max() <= 1e-6 * np.abs(S).max()
    # the rack moves both wheels: toe of each wheel responds
    assert abs(C[5, 12]) > 1e-3 and abs(C[11, 12]) > 1e-3


def _opposed_rate(model, z=1.0):
    r = [solve(model, _static(model, wheel_travel_mm={"front_left": s * z, "front_right": -s * z})) for s in (1, -1)]
    assert all(x.converged for x in r)
    return (r[0].channels["front_left.pad_force_N"] - r[1].channels["front_left.pad_force_N"]) / (
        r[0].channels["front_left.dZ_mm"] - r[1].channels["front_left.dZ_mm"])


def test_bar_roll_rate_equals_the_hand_formula_on_a_rigid_variant():
    """With rigid corner bushings (translations), the bar adds k_bar * (d twist / d z)^2 / 2 per wheel.

    The hand formula uses only the geometry: the lower arm's rotation per wheel travel (the corner's
    kinematics, from the bar-free solve), the drop link's direction and the arm's lever about the
    bar axis, all from the hardpoints."""
    bar_text = "rate_Nm_per_deg: 20"
    rigid = lambda m: m.with_bushing_scale(1e3, "chassis", directions=("x", "y", "z")).with_bushing_scale(  # noqa
        1e3, "wheel", directions=("x", "y", "z"))
    with_bar = rigid(load_model(AXLE))
    no_bar = rigid(_axle_variant(bar_text, "rate_Nm_per_deg: 0"))
    k_solver = _opposed_rate(with_bar) - _opposed_rate(no_bar)
    # hand: lower arm rotation per mm of wheel travel, from the bar-free kinematics
    m = no_bar
    hp = m.hardpoints
    dz = 0.5
    res = [solve(m, _static(m, wheel_travel_mm={"front_left": s * dz, "front_right": -s * dz})) for s in (1, -1)]
    axis = hp["LARc_L"] - hp["LAFc_L"]
    axis /= np.linalg.norm(axis)
    rot = [r.body_pose("lower_arm_L")[1] for r in res]
    W = (rot[0] - rot[1]) / (res[0].channels["front_left.dZ_mm"] - res[1].channels["front_left.dZ_mm"])
    omega = np.array([W[2, 1], W[0, 2], W[1, 0]])  # d(rotation)/dz at design, rad/mm
    omega = (omega @ axis) * axis  # the arm turns about its pivot axis
    p_link, p_arm = hp["ARB_link_L"], hp["ARB_arm_L"]
    u = (p_arm - p_link) / np.linalg.norm(p_arm - p_link)
    v_link = np.cross(omega, p_link - hp["LAFc_L"])  # mm per mm of wheel travel
    bar_axis = m.anti_roll_bars[0].axis
    lever = np.cross(p_arm - hp["ARB_pivot_L"], u) @ bar_axis  # mm: moment arm of the link force
    dtheta_dz = (v_link @ u) / lever  # rad per mm, one arm; the other turns the opposite way
    k_bar_rad = 20e3 * 180.0 / np.pi  # N*mm/rad
    k_hand = 2.0 * k_bar_rad * dtheta_dz ** 2  # per wheel: bar energy k (2 a z)^2 / 2 over two pads
    assert k_solver == pytest.approx(k_hand, rel=0.02), (k_solver, k_hand)
    # the bar's motion ratio channel (its arm's turn per mm of the wheel's bump) is that lever ratio
    mr = solve(with_bar, LoadCase.zero()).channels["front_left.front_bar.motion_ratio_deg_per_mm"]
    assert abs(mr) == pytest.approx(abs(np.degrees(dtheta_dz)), rel=0.01), (mr, np.degrees(dtheta_dz))
    # on the compliant bundled axle the bushings act in series with the bar: less at the wheel
    k_compliant = _opposed_rate(load_model(AXLE)) - _opposed_rate(_axle_variant(bar_text, "rate_Nm_per_deg: 0"))
    assert k_compliant < k_solver


def test_roll_gradients_match_finite_differences(axle):
    """The roll sequence's fitted gradients (through rows and summary, as a run reports them)
    against central differences of the solver at +-0.5 mm of opposed pad travel."""
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import iter_steps
    from virtual_kc.kc.sequence_file import load_sequence
    seq = load_sequence("roll")
    rows = [row_of(s) for s in iter_steps(axle, seq)]
    g = summary_from_rows(rows, run_meta(axle, seq))["gradients"]
    d = 0.5
    a, b = (solve(axle, LoadCase(wheel_travel_mm={"front_left": s * d, "front_right": -s * d})).channels
            for s in (-1, 1))  # a: left down, right up = positive roll
    dphi = a["roll_angle_deg"] - b["roll_angle_deg"]
    assert dphi > 0
    fd = {"roll_stiffness_Nm_per_deg": (a["roll_moment_Nm"] - b["roll_moment_Nm"]) / dphi,
          "front_bar.bar_roll_stiffness_Nm_per_deg":  # bar's term of the elastic energy in roll
              (a["front_bar.torque_Nm"] - b["front_bar.torque_Nm"]) / dphi
              * (a["front_bar.twist_deg"] - b["front_bar.twist_deg"]) / dphi,
          "front_left.roll_steer_deg_per_deg": (a["front_left.dToe_deg"] - b["front_left.dToe_deg"]) / dphi,
          "front_right.roll_camber_deg_per_deg": (a["front_right.dCamber_deg"] - b["front_right.dCamber_deg"]) / dphi}
    for key, ref in fd.items():
        assert g[key]["status"] == "ok" and g[key]["n_points"] >= 5
        assert g[key]["value"] == pytest.approx(ref, rel=0.02), (key, g[key]["value"], ref)
    # mirror: the right wheel reports what the left reports, with the sign of the roll
    assert g["front_right.roll_steer_deg_per_deg"]["value"] == pytest.approx(
        -g["front_left.roll_steer_deg_per_deg"]["value"], rel=1e-9)
    # the bar carries a part of the roll moment, not all of it and not nothing
    share = g["front_bar.bar_roll_stiffness_Nm_per_deg"]["value"] / g["roll_stiffness_Nm_per_deg"]["value"]
    assert 0.2 < share < 0.6


HAND_BAR = """
name: dw_axle_bar_by_hand
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  front_left:  {file: double_wishbone.yaml, suffix: _L}
  front_right: {file: double_wishbone.yaml, mirror: true, suffix: _R}
hardpoints:
  ARB_pivot_L: [-250, 330, 260]
  ARB_pivot_R: [-250, -330, 260]
  ARB_arm_L:   [-50, 520, 320]
  ARB_arm_R:   [-50, -520, 320]
  ARB_link_L:  [-50, 520, 200]
  ARB_link_R:  [-50, -520, 200]
  front_bar_centre: [-250, 0, 260]
bushing_types:   # the bar along Y and the vertical drop links need no orientation: frames = vehicle axes
  pivot:       {x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 0, ry: 0, rz: 0}
  torsion:     {x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 1.0e7, ry: 20000, rz: 1.0e7}   # 20 N*m/deg about Y
  link_top:    {x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 0, ry: 0, rz: 100}             # the link's spin held here
  link_bottom: {x: 1.0e5, y: 1.0e5, z: 1.0e5, rx: 0, ry: 0, rz: 0}
bodies:
  front_bar_arm_left:  {points: [ARB_pivot_L, ARB_arm_L, front_bar_centre], reference: ARB_pivot_L}
  front_bar_arm_right: {points: [ARB_pivot_R, ARB_arm_R, front_bar_centre], reference: ARB_pivot_R}
spring_rods:
  front_bar_link_left:  {role: link, ends: [ARB_arm_L, ARB_link_L], axial: 1.0e5}
  front_bar_link_right: {role: link, ends: [ARB_arm_R, ARB_link_R], axial: 1.0e5}
bushings:
  front_bar_pivot_left:  {connects: [chassis, front_bar_arm_left], at: ARB_pivot_L, stiffness: pivot}
  front_bar_pivot_right: {connects: [chassis, front_bar_arm_right], at: ARB_pivot_R, stiffness: pivot}
  front_bar_torsion:     {connects: [front_bar_arm_left, front_bar_arm_right], at: front_bar_centre, stiffness: torsion}
  front_bar_link_left_top:     {connects: [front_bar_arm_left, front_bar_link_left], at: ARB_arm_L, stiffness: link_top}
  front_bar_link_left_bottom:  {connects: [front_bar_link_left, lower_arm_L], at: ARB_link_L, stiffness: link_bottom}
  front_bar_link_right_top:    {connects: [front_bar_arm_right, front_bar_link_right], at: ARB_arm_R, stiffness: link_top}
  front_bar_link_right_bottom: {connects: [front_bar_link_right, lower_arm_R], at: ARB_link_R, stiffness: link_bottom}
"""


def test_a_bar_written_out_by_hand_is_the_same_bar(axle):
    """The anti_roll_bars element and the same bar written from bodies, spring rods and bushings
    give the same answer to 1e-9, in roll and under loads."""
    hand = model_from_text(HAND_BAR, str(AXLE))
    assert hand.n_unknowns == axle.n_unknowns and not hand.anti_roll_bars
    cases = [_static(axle, fy=(-3000.0, -1000.0), mz=(40e3, 0.0), rack_mm=4.0),
             LoadCase(wheel_travel_mm={"front_left": 30.0, "front_right": -30.0})]
    for lc in cases:
        a, b = solve(axle, lc), solve(hand, lc)
        assert a.converged and b.converged
        common = [k for k in b.channels if k in a.channels]
        assert len(common) > 40 and "front_bar_link_left.force_N" in common
        for k in common:
            assert a.channels[k] == pytest.approx(b.channels[k], abs=1e-9, rel=1e-9), k
        assert abs(a.bushings["front_bar_torsion"].moment_local_Nmm[1]
                   - b.bushings["front_bar_torsion"].moment_local_Nmm[1]) < 1e-6


def test_ackermann_formula_and_the_steer_run():
    from virtual_kc.analysis.ackermann import ackermann
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import iter_steps
    from virtual_kc.kc.sequence_file import load_sequence
    import math
    t, L = 1500.0, 2700.0
    outer = 10.0
    ideal = math.degrees(math.atan(1 / (1 / math.tan(math.radians(outer)) - t / L)))
    assert ackermann(ideal, outer, t, L)["ackermann_pct"] == pytest.approx(100.0)  # left turn, left wheel inner
    assert ackermann(outer, outer, t, L)["ackermann_pct"] == pytest.approx(0.0)  # parallel steer
    right = ackermann(-outer, -ideal, t, L)  # a right turn: the right wheel is inner
    assert right["turn"] == "right" and right["ackermann_pct"] == pytest.approx(100.0)
    # the steer sequence on the axle: the summary's Ackermann is that of the rows at full rack travel
    m = load_model(AXLE)
    seq = load_sequence("steer").thinned(3)
    rows = [row_of(s) for s in iter_steps(m, seq)]
    s = summary_from_rows(rows, run_meta(m, seq))
    turns = {tt["rack_mm"]: tt for tt in s["ackermann"]["turns"]}
    assert set(turns) == {30.0, -30.0}
    r = next(r for r in rows if float(r["rack_mm"]) == 30.0)
    ref = ackermann(float(r["front_left.dSteer_deg"]), float(r["front_right.dSteer_deg"]), t, L)
    assert turns[30.0]["ackermann_pct"] == pytest.approx(ref["ackermann_pct"], rel=1e-12)
    assert turns[30.0]["turn"] != turns[-30.0]["turn"]


def test_the_bar_gives_less_at_the_wheels_than_its_ideal(axle):
    """The bar's effective share of the roll stiffness (fitted) against its ideal one (rate x the
    rigid variant's twist per roll, squared) that summary.json and the report set side by side."""
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import iter_steps
    from virtual_kc.kc.sequence_file import load_sequence
    seq = load_sequence("roll")
    meta = run_meta(axle, seq)
    ideal = meta["model"]["anti_roll_bars_ideal"]["front_bar"]
    s = summary_from_rows([row_of(x) for x in iter_steps(axle, seq)], meta)
    eff = s["gradients"]["front_bar.bar_roll_stiffness_Nm_per_deg"]["value"]
    assert ideal["ideal_roll_stiffness_Nm_per_deg"] == pytest.approx(20.0 * ideal["twist_per_roll_ideal"] ** 2)
    assert 0.8 < eff / ideal["ideal_roll_stiffness_Nm_per_deg"] < 1.0


@pytest.mark.ros
def test_the_rig_publishes_both_wheels_of_an_axle(tmp_path, ros_env):
    """``rig --sequence roll`` on the axle: the example bench subscriber (another process) gets
    every step on both wheels' pose and channels topics and the bar's bushings, with the values of
    results.csv after the SI conversion."""
    import json
    import subprocess
    import sys
    from virtual_kc.kc.rows import read_csv
    repo = Path(__file__).resolve().parents[1]
    sub = subprocess.Popen([sys.executable, str(repo / "examples" / "bench_subscriber.py"), "--jsonl",
                            "--timeout", "60"], env=ros_env, stdin=subprocess.DEVNULL,
                           stdout=open(tmp_path / "sub.jsonl", "w"), stderr=subprocess.PIPE, text=True)
    try:
        assert sub.stderr.readline().strip() == "READY"
        rig = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", "--sequence", "roll", "--model",
                              str(AXLE), "--out", str(tmp_path / "run"), "--no-rerun", "--wait-for-subscribers", "1"],
                             env=ros_env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
        assert rig.returncode == 0, rig.stderr[-3000:]
        sub.wait(timeout=60)
        assert sub.returncode == 0, sub.stderr.read()[-3000:]
    finally:
        if sub.poll() is None:
            sub.kill()
    got = {}
    for line in (tmp_path / "sub.jsonl").read_text().splitlines():
        d = json.loads(line)
        got.setdefault(d["topic"], []).append(d)
    rows = read_csv(tmp_path / "run" / "results.csv")
    assert len(rows) == 41
    for w in ("front_left", "front_right"):
        poses = got[f"/virtual_kc/{w}/wheel/pose"]
        chans = got[f"/virtual_kc/{w}/wheel/channels"]
        assert len(poses) == len(chans) == 41
        for d, r in zip(chans, rows):
            values = dict(zip(d["msg"]["name"], d["msg"]["position"]))
            assert values["dZ_m"] == float(r[f"{w}.dZ_mm"]) * 1e-3
            assert values["dToe_rad"] == pytest.approx(math.radians(float(r[f"{w}.dToe_deg"])), abs=1e-15)
        for d, r in zip(poses, rows):
            assert d["msg"]["pose"]["position"]["z"] == pytest.approx(  # the design wheel centre is 320 mm up
                (320.0 + float(r[f"{w}.dZ_mm"])) * 1e-3, abs=1e-12)
    axle_ch = got["/virtual_kc/axle/channels"]
    values = dict(zip(axle_ch[-1]["msg"]["name"], axle_ch[-1]["msg"]["position"]))
    assert values["front_bar.twist_rad"] == pytest.approx(math.radians(float(rows[-1]["front_bar.twist_deg"])))
    assert len(got["/virtual_kc/bushings/front_bar_torsion"]) == 41
    assert len(got["/virtual_kc/front_left/bushings/UAFc_L"]) == 41


@pytest.mark.parametrize("sequence", ["roll", "steer"])
def test_an_axle_run_exports_byte_for_byte(tmp_path, sequence):
    """results.csv and summary.json of an axle run (per-wheel columns, roll, Ackermann, the
    compliance matrix) come back from the MCAP recording alone, byte for byte."""
    from virtual_kc.apps.run import run_sequence
    from virtual_kc.kc.sequence_file import load_sequence
    from virtual_kc.recording.export import main as export_main
    run_dir = tmp_path / "run"
    seq = load_sequence(sequence).thinned(5)
    out = run_sequence(seq, model=load_model(AXLE), out_dir=run_dir, rerun=None, progress=False, plots=False)
    assert out.exit_code == 0
    exported = tmp_path / "exported"
    assert export_main([str(run_dir / "bag"), "--out", str(exported)]) == 0
    for name in ("results.csv", "summary.json"):
        assert (exported / name).read_bytes() == (run_dir / name).read_bytes(), name
    import json
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["model"]["axle_compliance_design"]["columns"][-1] == "rack_mm"
    assert ("ackermann" in s) == (sequence == "steer")


def test_the_axle_roll_centre_from_both_sides(axle):
    """Both sides' front-view lines: on the mirror-symmetric axle they cross on the centre line at
    the single corner's roll centre height; under a lateral load the roll centre moves sideways."""
    r = solve(axle, _static(axle))
    ch = r.channels
    assert abs(ch["axle_roll_centre_y_mm"]) < 1e-6
    assert ch["axle_roll_centre_height_mm"] == pytest.approx(ch["front_left.roll_centre_height_mm"], abs=1e-6)
    assert ch["front_left.roll_centre_height_mm"] == pytest.approx(ch["front_right.roll_centre_height_mm"], abs=1e-6)
    loaded = solve(axle, _static(axle, fy=(-3000.0, -3000.0))).channels
    assert abs(loaded["axle_roll_centre_y_mm"]) > 10.0


def test_modes_of_the_axle_heave_and_roll(axle):
    """Wheel hop in phase (heave) is the corner's: the bar does not twist; in opposition (roll) the
    bar's roll wheel rate adds: f_roll / f_heave = sqrt((k_wheel + k_bar) / k_wheel)."""
    from virtual_kc import modes
    corner = load_model(CONFIG / "double_wishbone.yaml")
    f_corner = modes(solve(corner, LoadCase.at_wheel(corner, (0.0, 0.0, 4709.0)))).frequencies_Hz[0]
    mr = modes(solve(axle, _static(axle)))
    heave, roll = mr.frequencies_Hz[0], mr.frequencies_Hz[1]
    assert heave == pytest.approx(f_corner, rel=1e-6)
    k_wheel = _opposed_rate(_axle_variant("rate_Nm_per_deg: 20", "rate_Nm_per_deg: 0"))
    k_axle = _opposed_rate(axle)
    # the free wheel (no pad) against the pad's displacement control: the ratio of the rates holds
    assert roll / heave == pytest.approx(math.sqrt(k_axle / k_wheel), rel=0.02)


def test_an_axle_run_folder_and_its_recording_make_the_same_model_again(tmp_path, monkeypatch):
    """An axle of the user's own corner files: the run folder (model.yaml + corners/) and the MCAP
    recording alone make the same model again, wherever they are read from. The user's corner is
    called double_wishbone.yaml like the bundled one but has half its spring rate: a copy of the
    axle file alone would have loaded the bundled corner (a stiffer axle) without a word."""
    from virtual_kc.apps.run import run_sequence
    from virtual_kc.kc.sequence_file import load_sequence
    from virtual_kc.model.sources import corner_texts
    from virtual_kc.recording.export import main as export_main
    from virtual_kc.sinks.mcap_reader import read_attachments
    from virtual_kc.sinks.mcap_sink import mcap_path_of

    user = tmp_path / "user"
    user.mkdir()
    corner = (CONFIG / "double_wishbone.yaml").read_text(encoding="utf-8")
    assert "axial: {type: linear, rate: 60}" in corner
    (user / "double_wishbone.yaml").write_text(corner.replace("axial: {type: linear, rate: 60}",
                                                              "axial: {type: linear, rate: 30}"), encoding="utf-8")
    (user / "axle.yaml").write_text(AXLE.read_text(encoding="utf-8"), encoding="utf-8")
    mine = load_model(user / "axle.yaml")
    lc = LoadCase(wheel_travel_mm={"front_left": 30.0, "front_right": -30.0})
    want = solve(mine, lc).channels
    stiffer = solve(load_model(AXLE), lc).channels
    assert abs(want["roll_moment_Nm"]) < 0.9 * abs(stiffer["roll_moment_Nm"])  # the user's corner counts

    run_dir = tmp_path / "run"
    out = run_sequence(load_sequence("roll").thinned(5), model=mine, out_dir=run_dir, rerun=None, progress=False,
                       plots=False)
    assert out.exit_code == 0
    assert sorted(p.name for p in (run_dir / "corners").iterdir()) == ["double_wishbone.yaml"]
    monkeypatch.chdir(tmp_path)  # neither the user's folder nor the run folder
    att = {a.name: a.data.decode("utf-8") for a in read_attachments(mcap_path_of(run_dir))}
    assert set(att) >= {"model.yaml", "sequence.yaml", "corners/double_wishbone.yaml"}
    exported = tmp_path / "exported"
    assert export_main([str(run_dir / "bag"), "--out", str(exported), "--inputs"]) == 0
    for again in (load_model(run_dir / "model.yaml"), load_model(exported / "model.yaml"),
                  model_from_text(att["model.yaml"], "model.yaml", corner_texts(att))):
        got = solve(again, lc).channels
        assert again.n_unknowns == mine.n_unknowns
        for k in ("roll_moment_Nm", "front_left.dToe_deg", "front_right.dCamber_deg"):
            assert got[k] == pytest.approx(want[k], rel=1e-12, abs=1e-12), k


def test_portable_sources_point_every_corner_at_its_copy_or_say_why_not():
    """The ``file:`` value on its own line is pointed at the copy too; a value written so that it
    cannot be found in the text (an escape in a quoted scalar) is an error naming the file, line
    and field, never a set that does not reload."""
    import yaml

    from virtual_kc.model.sources import corner_texts, portable_sources
    base = AXLE.read_text(encoding="utf-8")
    text = base.replace("{file: double_wishbone.yaml, suffix: _L}", "\n    file:\n      double_wishbone.yaml\n    suffix: _L")
    src = portable_sources(model_from_text(text, str(AXLE)))
    again = model_from_text(src["model.yaml"], "model.yaml", corner_texts(src))
    assert again.n_unknowns == load_model(AXLE).n_unknowns
    files = [c["file"] for c in yaml.safe_load(src["model.yaml"])["corners"].values()]
    assert files == ["corners/double_wishbone.yaml"] * 2
    text = base.replace("{file: double_wishbone.yaml, suffix: _L}", '{file: "double_wishbone\\x2eyaml", suffix: _L}')
    m = model_from_text(text, str(AXLE))
    with pytest.raises(ValueError, match=r"double_wishbone_axle.yaml:\d+: corners\.front_left\.file"):
        portable_sources(m)
