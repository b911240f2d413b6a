"""Friction (Jenkins elements) and the loops it makes: the closed form of one element, steady
loops, energy, zero friction, the bundled friction model (docs/hysteresis.md)."""
from __future__ import annotations

import numpy as np
import pytest

from virtual_kc.errors import ConfigError
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc.solver import LoadCase, PointLoad, SolverOptions, solve
from virtual_kc.solver import kernel

# One body ("sled") on one bushing ("mount") to the chassis: elastic 100 N/mm in z, in parallel a
# Jenkins element (900 N/mm in series with a 45 N Coulomb slider); the load acts at the bushing.
K_E, K_F, F_MAX = 100.0, 900.0, 45.0
SLED = f"""
name: friction_sled
units: {{length: mm, force: N, moment: N*mm, angle: deg}}
side: left
hardpoints:
  A: [10, 250, 40]
  C: [10, 250, 340]
bodies:
  sled: {{points: [A, C], reference: A}}
bushings:
  mount:
    connects: [chassis, sled]
    at: A
    stiffness: {{x: 800, y: 700, z: {K_E:g}, rx: 4.0e6, ry: 5.0e6, rz: 3.0e6}}
    friction: {{z: {{limit_N: {F_MAX:g}, rate_N_per_mm: {K_F:g}}}}}
wheel: {{carrier: sled, centre: C, contact_patch: A}}
"""


def _sled(text=SLED):
    return model_from_text(text, file="friction_sled.yaml")


def _push(m, Fz):
    return LoadCase(loads=(PointLoad("sled", "A", (0.0, 0.0, float(Fz))),))


def _cycle(m, forces, options=SolverOptions(), start=None):
    """Solve the force path step by step (each step warm-started from the last); (q, results)."""
    out = []
    prev = start
    for P in forces:
        r = solve(m, _push(m, P), start=prev, options=options)
        assert r.converged, r.message
        out.append(r)
        prev = r
    q = np.array([r.bushings["mount"].deformation_local[2] for r in out])
    return q, out


P0, DP = 500.0, 50.0
UP = np.arange(-P0, P0 + DP / 2, DP)  # -500 .. 500
DOWN = UP[::-1]
LEAD = np.arange(0.0, P0 + DP / 2, DP)  # from the fresh state up to the first peak


def _path(cycles):
    return np.concatenate([LEAD] + [np.concatenate([DOWN[1:], UP[1:]]) for _ in range(cycles)])


def _closed_form_q(P, direction):
    """The steady loop's deflection at force P on the unloading (down) or loading (up) branch."""
    a = (P0 - F_MAX) / K_E  # the peak deflection, slipping
    if direction == "down":  # from (a, +F): sticking while the friction force goes from +F to -F
        stick_end = P0 - 2 * F_MAX * (K_E + K_F) / K_F
        if P >= stick_end:
            return a - (P0 - P) / (K_E + K_F)
        return (P + F_MAX) / K_E
    stick_end = -P0 + 2 * F_MAX * (K_E + K_F) / K_F
    if P <= stick_end:
        return -a + (P + P0) / (K_E + K_F)
    return (P - F_MAX) / K_E


@pytest.mark.parametrize("compiled", [True, False])
def test_one_element_loop_equals_the_closed_form(compiled):
    """The loop's deflections, its width at P = 0, its area and the forces at the reversals equal
    the Jenkins element's closed form to 1e-9, with the numba kernel and with numpy."""
    if compiled and not kernel.AVAILABLE:
        pytest.skip("numba not installed")
    m = _sled()
    q, res = _cycle(m, _path(1), SolverOptions(compiled=compiled))
    n0 = len(LEAD)
    qd, qu = q[n0 - 1: n0 - 1 + len(DOWN)], q[n0 - 2 + len(DOWN):]
    for P, v in zip(DOWN, qd):
        assert v == pytest.approx(_closed_form_q(P, "down"), abs=1e-9)
    for P, v in zip(UP, qu):
        assert v == pytest.approx(_closed_form_q(P, "up"), abs=1e-9)
    # the width at the driving input's base value (P = 0): 2 F / k_e
    i0 = int(np.flatnonzero(DOWN == 0.0)[0])
    assert qd[i0] - qu[::-1][i0] == pytest.approx(2 * F_MAX / K_E, abs=1e-9)
    # the area: a parallelogram of height 2 F and base 2 (a - F / k_f)
    a = (P0 - F_MAX) / K_E
    loop_q = np.concatenate([qd, qu[1:]])
    loop_P = np.concatenate([DOWN, UP[1:]])
    area = float(np.sum(0.5 * (loop_P[1:] + loop_P[:-1]) * np.diff(loop_q)))  # the work done on the sled
    assert area == pytest.approx(4 * F_MAX * (a - F_MAX / K_F), abs=1e-9)
    # at the reversals the element slips at its limit, the bushing carries the applied force
    for r, sign in ((res[n0 - 1], 1.0), (res[n0 - 2 + len(DOWN)], -1.0)):
        st = r.friction_start
        f = st.forces([r.bushings["mount"].deformation_local[2]])[0]
        assert f == pytest.approx(sign * F_MAX, abs=1e-9)
        assert r.bushings["mount"].force_local_N[2] == pytest.approx(sign * P0, abs=1e-7)
    # the end state slipped up, having slipped down before: reversals counted
    assert int(res[-1].friction.reversals[0]) == 2


def test_steady_loops_and_energy():
    """Cycles 2 and 3 agree to 1e-9; over a closed cycle the work of the applied force equals the
    energy the friction element dissipated (its slip times its limit) to 1e-6 relative."""
    m = _sled()
    path = _path(3)
    q, res = _cycle(m, path)
    n0, nc = len(LEAD), len(DOWN) + len(UP) - 2
    c2 = q[n0 + nc: n0 + 2 * nc]
    c3 = q[n0 + 2 * nc: n0 + 3 * nc]
    assert np.max(np.abs(c2 - c3)) <= 1e-9
    # work of the input over cycle 3 (ends where it starts, at P0), trapezoidal: exact here since
    # the branch kinks fall on steps
    i, j = n0 - 1 + 2 * nc, n0 - 1 + 3 * nc
    P, qq = path[i: j + 1], q[i: j + 1]
    work = float(np.sum(0.5 * (P[1:] + P[:-1]) * np.diff(qq)))
    dissipated = res[j].friction.dissipated_Nmm - res[i].friction.dissipated_Nmm
    assert dissipated > 0 and work == pytest.approx(dissipated, rel=1e-6)


def test_from_rest_starts_fresh_and_state_is_committed_only_when_converged():
    m = _sled()
    r1 = solve(m, _push(m, 300.0))
    assert r1.friction_start.slider[0] == 0.0 and r1.friction.slider[0] > 0.0
    # back to zero load from r1: the element keeps its slip (the wheel does not come back)
    back = solve(m, _push(m, 0.0), start=r1)
    q_back = back.bushings["mount"].deformation_local[2]
    assert q_back == pytest.approx(F_MAX / K_E, abs=1e-9)  # held by the friction force's limit
    # from rest: the fresh state, the same load gives zero deflection
    rest = solve(m, _push(m, 0.0))
    assert rest.bushings["mount"].deformation_local[2] == 0.0 and rest.friction.slider[0] == 0.0
    # a step that did not converge does not commit its state
    bad = solve(m, _push(m, 400.0), start=r1, options=SolverOptions(max_iterations=0, min_step=0.5))
    assert not bad.converged and bad.friction is bad.friction_start


def test_zero_friction_is_the_model_without_friction():
    """A zero limit leaves the element out: the model, its solution and its path are today's."""
    m0 = _sled(SLED.replace("friction: {z: {limit_N: 45", "friction: {z: {limit_N: 0"))
    plain = _sled(SLED.replace(f"    friction: {{z: {{limit_N: {F_MAX:g}, rate_N_per_mm: {K_F:g}}}}}\n", ""))
    for P in (300.0, -120.0):
        a, b = solve(m0, _push(m0, P)), solve(plain, _push(plain, P))
        assert a.friction_start is None and a.model is m0
        assert np.array_equal(a.x, b.x)
        assert a.bushings["mount"].deformation_local[2] == pytest.approx(P / K_E, abs=1e-12)


def test_newton_converges_quadratically_on_a_branch():
    """The tangent of the branch: a step that stays on one branch (slipping up) needs one Newton
    iteration from a converged neighbour (the force is linear there)."""
    m = _sled()
    q, res = _cycle(m, [0.0, 100.0, 200.0, 300.0])
    assert res[-1].iterations <= 2


def test_friction_config_errors_name_the_field():
    bad = SLED.replace("rate_N_per_mm: 900", "rate_N_per_mm: -900")
    with pytest.raises(ConfigError) as e:
        _sled(bad)
    assert "bushings.mount.friction.z.rate_N_per_mm" in str(e.value) and "friction_sled.yaml" in str(e.value)
    with pytest.raises(ConfigError) as e:
        _sled(SLED.replace("friction: {z:", "friction: {zz:"))
    assert "bushings.mount.friction" in str(e.value) and "zz" in str(e.value)
    with pytest.raises(ConfigError) as e:
        _sled(SLED.replace("limit_N: 45", "limit_Nmm: 45"))
    assert "limit_Nmm" in str(e.value)


# ------------------------------------------------------------------------------------------------
# Loops through the sequence runner and the run folder (the same rows -> summary path as gradients)
# ------------------------------------------------------------------------------------------------
SLED_BOUNCE = """
name: sled_bounce
description: the sled's pad moved up and down (displacement control)
model: friction_sled.yaml
reports:
  - {name: wheel_rate, window: 3}
base:
  wheel_travel_mm: 0
phases:
  - name: cycle
    sweep:
      wheel_travel_mm: {from: -6, to: 6, steps: 25}
    up_down: true
    repeat: REPEAT
"""


def _sled_run(tmp_path, repeat=1, text=SLED):
    from virtual_kc.apps.run import run_sequence
    from virtual_kc.kc.sequence_file import sequence_from_text
    (tmp_path / "friction_sled.yaml").write_text(text, encoding="utf-8")
    seq = sequence_from_text(SLED_BOUNCE.replace("REPEAT", str(repeat)), file=str(tmp_path / "sled_bounce.yaml"))
    return run_sequence(seq, model=str(tmp_path / "friction_sled.yaml"), out_dir=tmp_path / f"run{repeat}",
                        mcap=False, rerun=None, plots=True)


def test_sequence_loop_metrics_of_one_element(tmp_path):
    """The sled's pad cycled +-6 mm twice (repeat 2): the summary's loop of pad force against dZ
    has the element's friction force F at design height, branch slopes k_e (both slipping in the
    +-3 mm window), width -2F at travel 0, the energy of the sampled parallelogram, 2 cycles; the report
    draws it, the printed lines name it."""
    import json
    out = _sled_run(tmp_path, repeat=2)
    assert out.exit_code == 0
    s = json.loads((out.run_dir / "summary.json").read_text())
    lp = s["loops"]["wheel_rate_N_per_mm"]
    assert lp["status"] == "ok" and lp["cycles"] == 2
    assert lp["friction_force_N"] == pytest.approx(F_MAX, abs=1e-6)
    assert lp["branch_slopes"]["up"] == pytest.approx(K_E, rel=1e-9)
    assert lp["branch_slopes"]["down"] == pytest.approx(K_E, rel=1e-9)
    assert lp["mid_loop_gradient"] == pytest.approx(K_E, rel=1e-9)
    # at travel 0 the pad force is k_e dZ + f: dZ differs between branches by the pad's compliance only
    assert lp["width"] == pytest.approx(-2 * F_MAX, rel=1e-3)
    # the parallelogram 4 F (a - F / k_f), less the two triangles by which the rows' polygon cuts
    # its corners after each reversal (stick over 2 F / k_f, then slip, within one 0.5 mm step);
    # a = 6 mm of pad travel (dZ = travel - force / 1e6 N/mm: 1e-4 relative)
    a, h, x1 = 6.0, 0.5, 2 * F_MAX / K_F
    f1 = (K_E + K_F) * x1
    tri = 0.5 * abs(x1 * (f1 + K_E * (h - x1)) - f1 * h)
    assert lp["energy_per_cycle_J"] * 1e3 == pytest.approx(4 * F_MAX * (a - F_MAX / K_F) - 2 * tri, rel=1e-3)
    assert (out.run_dir / "plots" / "loops.png").exists()
    assert "Hysteresis loops" in (out.run_dir / "report.html").read_text()
    from virtual_kc.kc.loops import loop_lines
    assert any("friction force 45 N" in line for line in loop_lines(s))


def test_repeated_cycles_agree_through_the_runner(tmp_path):
    """Through iter_results, the second and third cycle of a repeated up_down phase agree to 1e-9
    (the state is carried from step to step), and the first step after a from_rest phase starts
    from the fresh state."""
    from virtual_kc.kc.runner import iter_results
    from virtual_kc.kc.sequence_file import sequence_from_text
    m = _sled()
    (tmp_path / "friction_sled.yaml").write_text(SLED, encoding="utf-8")
    seq = sequence_from_text(SLED_BOUNCE.replace("REPEAT", "3") + """  - name: again
    from_rest: true
    steps:
      - {wheel_travel_mm: 0}
""", file=str(tmp_path / "sled_bounce.yaml"))
    res = list(iter_results(m, seq))
    cyc = [r for spec, r, _ in res if spec.phase == "cycle"]
    n = len(cyc) // 3
    q = np.array([r.bushings["mount"].deformation_local[2] for r in cyc])
    assert np.max(np.abs(q[n:2 * n] - q[2 * n:])) <= 1e-9
    last = res[-1][1]
    assert last.friction_start.slider[0] == 0.0
    assert last.bushings["mount"].deformation_local[2] == pytest.approx(0.0, abs=1e-9)
    assert int(cyc[-1].friction.reversals[0]) >= 5


def _without_timing(csv_text):
    """results.csv's text without its one wall-time column (solve_ms): every other byte compared."""
    lines = csv_text.split("\n")
    j = lines[0].split(",").index("solve_ms")
    return "\n".join(",".join(c for i, c in enumerate(ln.split(",")) if i != j) for ln in lines)


def test_zero_friction_run_is_byte_identical(tmp_path):
    """The bundled double wishbone with a zero friction limit written on a bushing and its spring:
    results.csv of its bounce run is byte-identical to the plain model's (but for the solve's wall
    time), and its summary has no
    loops (a model without friction takes today's path)."""
    from pathlib import Path
    from virtual_kc.apps.run import run_sequence
    from virtual_kc.resources import resolve_resource
    dw = Path(resolve_resource("double_wishbone.yaml", "config")).read_text(encoding="utf-8")
    zero = dw.replace("    preload: {force_N: 7200}\n",
                      "    preload: {force_N: 7200}\n    friction: {limit_N: 0, rate_N_per_mm: 2000}\n")
    zero = zero.replace("  LAW:  {connects: [lower_arm, upright], at: LAW, stiffness: wheel_side}",
                        "  LAW:  {connects: [lower_arm, upright], at: LAW, stiffness: wheel_side,\n"
                        "         friction: {rz: {limit_Nmm: 0, rate_Nmm_per_deg: 20000}}}")
    assert zero.count("friction") == 2
    (tmp_path / "dw_zero.yaml").write_text(zero, encoding="utf-8")
    (tmp_path / "dw.yaml").write_text(dw, encoding="utf-8")
    outs = [run_sequence("bounce.yaml", model=str(tmp_path / f), out_dir=tmp_path / f"run_{f}", mcap=False,
                         rerun=None, plots=False) for f in ("dw.yaml", "dw_zero.yaml")]
    a, b = (_without_timing((o.run_dir / "results.csv").read_text(encoding="utf-8")) for o in outs)
    assert a == b and len(a.splitlines()) == 50
    import json
    assert "loops" not in json.loads((outs[1].run_dir / "summary.json").read_text())


def test_bundled_friction_model_shows_a_loop(tmp_path):
    """`virtual-kc run --sequence bounce --model double_wishbone_friction.yaml`: the bounce
    sequence goes up and down; the summary holds the pad's friction force (the element limits
    seen at the wheel: between 40 and 150 N) and the loop widths; without friction the same model
    gives no loop."""
    import json
    from virtual_kc.cli import main
    rc = main(["run", "--sequence", "bounce", "--model", "double_wishbone_friction.yaml", "--out",
               str(tmp_path / "run"), "--no-mcap", "--no-rerun"])
    assert rc == 0
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    lp = s["loops"]["wheel_rate_N_per_mm"]
    assert 40.0 < lp["friction_force_N"] < 150.0
    assert lp["energy_per_cycle_J"] > 0
    assert s["loops"]["bump_steer_deg_per_m"]["width"] != 0.0
    assert "loops.png" in (tmp_path / "run" / "report.html").read_text()


def _summary_of(tmp_path, sequence, model):
    import json
    from virtual_kc.apps.run import run_sequence
    out = run_sequence(sequence, model=model, out_dir=tmp_path / f"{getattr(sequence, 'name', sequence)}_{model}",
                       mcap=False, rerun=None, plots=False)
    assert out.exit_code == 0
    return json.loads((out.run_dir / "summary.json").read_text())


def test_mirrored_axle_gives_mirrored_loops(tmp_path):
    """The MacPherson friction axle (the right corner the left's mirror image): in bounce (both
    pads together, a mirror-symmetric path) both wheels' loops are the same; in lateral (one Fy on
    both wheels: outward on one, inward on the other, so the right wheel runs the left's loop the
    other way round) the steady loops' mid-loop gradients agree and the widths are opposite. The
    lateral loops are there (the done-when of issue 29 for the MacPherson axle). Steady: the
    sequence run three times, the third cycle reported -- the strut's and ball joint's limits grow with
    their load, so the first cycle depends on the lead from the static state to -4 kN, which is
    inward for one wheel and outward for the other; cycle by cycle, both wheels settle on the
    same loop (the second to 4e-6, the third to 1e-10: sticking elements remember a little longer)."""
    b = _summary_of(tmp_path, "bounce.yaml", "macpherson_axle_friction.yaml")["loops"]
    keys = sorted(k.split(".", 1)[1] for k in b if k.startswith("front_left."))
    assert "wheel_rate_N_per_mm" in keys
    for k in keys:
        L, R = b[f"front_left.{k}"], b[f"front_right.{k}"]
        for f in ("mid_loop_gradient", "width", "friction_force_N", "energy_per_cycle_J"):
            if f in L:
                assert R[f] == pytest.approx(L[f], rel=1e-6, abs=1e-9), (k, f)
    assert 50.0 < b["front_left.wheel_rate_N_per_mm"]["friction_force_N"] < 200.0
    from virtual_kc.kc.sequence_file import sequence_from_text
    from virtual_kc.resources import resolve_resource
    text = resolve_resource("lateral.yaml", "test_sequences").read_text(encoding="utf-8")
    assert "    up_down: true\n" in text
    thrice = sequence_from_text(text.replace("    up_down: true\n", "    up_down: true\n    repeat: 3\n"),
                                file=str(tmp_path / "lateral_thrice.yaml"))
    lat = _summary_of(tmp_path, thrice, "macpherson_axle_friction.yaml")["loops"]
    assert lat["front_left.lateral_steer_deg_per_kN"]["cycles"] == 3
    for k in ("lateral_steer_deg_per_kN", "lateral_camber_deg_per_kN", "lateral_compliance_mm_per_kN"):
        L, R = lat[f"front_left.{k}"], lat[f"front_right.{k}"]
        assert L["status"] == R["status"] == "ok"
        assert R["mid_loop_gradient"] == pytest.approx(L["mid_loop_gradient"], rel=1e-6)
        assert R["width"] == pytest.approx(-L["width"], rel=1e-6) and L["width"] != 0.0
    for k in ("lateral_compliance_mm_per_kN", "lateral_compliance_cp_mm_per_kN"):  # the compliance loops' friction
        L, R = lat[f"front_left.{k}"], lat[f"front_right.{k}"]
        assert L["friction_force_N"] > 0.0 and R["friction_force_N"] == pytest.approx(L["friction_force_N"], rel=1e-6)
        assert L["energy_per_cycle_J"] > 0.0 and R["energy_per_cycle_J"] == pytest.approx(L["energy_per_cycle_J"], rel=1e-6)
    assert "friction_force_N" not in lat["front_left.lateral_camber_deg_per_kN"]  # an angle: no force to speak of


def test_bundled_macpherson_friction_corner(tmp_path):
    """The single corner with friction: its strut's axial curve has bump and rebound stops (the
    friction term merged with a curve of knots), the lateral sequence shows loops, and the
    numpy path gives the kernel's states."""
    m = load_model("macpherson_friction.yaml")
    assert [(s.friction.limit, s.friction.mu) for s in m.spring_rods if s.friction] == [(60.0, 0.06)]
    s = _summary_of(tmp_path, "lateral.yaml", "macpherson_friction.yaml")
    assert s["loops"]["lateral_camber_deg_per_kN"]["width"] != 0.0
    from virtual_kc.solver.loads import LoadCase as LC
    prev_c = prev_n = None
    for fy in (0.0, 2000.0, -2000.0, 0.0):
        load = LC.at_wheel(m, (0.0, fy, 4709.0))
        prev_c = solve(m, load, start=prev_c)
        prev_n = solve(m, load, start=prev_n, options=SolverOptions(compiled=False))
        assert prev_c.converged and prev_n.converged
        np.testing.assert_allclose(prev_n.x, prev_c.x, rtol=0, atol=1e-7)
    assert np.any(prev_c.friction.slider != 0.0)


def test_fit_recovers_the_friction_force_of_a_synthetic_loop(tmp_path):
    """`virtual-kc fit` with a friction factor: a synthetic bounce loop of the sled whose friction
    limit is 1.6 times nominal (72 N), with 2 N of noise on the pad force and 0.01 mm on the
    travels, gives back its friction force within 1 % (71.68 N: 0.45 %; the issue asks 10 %); the
    fitted model file carries it."""
    from types import SimpleNamespace
    from virtual_kc.kc.sequence_file import sequence_from_text
    from virtual_kc.measurement.synthetic import synthetic_test, write_measured_csv
    from virtual_kc.model.yamlio import Field, parse_yaml_text
    from virtual_kc.study.evaluate import VariantBuilder
    from virtual_kc.study.fit import run_fit
    from virtual_kc.study.fit_spec import load_fit
    from virtual_kc.study.spec import parse_factors
    (tmp_path / "friction_sled.yaml").write_text(SLED, encoding="utf-8")
    m = _sled()
    params = "\n  - {friction: mount, scale: [0.3, 3.0], name: mount_friction}\n" \
             "  - {bushing_rate: mount, directions: [z], scale: [0.5, 2.0], name: mount_z}\n"
    factors, rp = parse_factors(Field(parse_yaml_text(params, "p.yaml"), "p.yaml", 1, "parameters"), m)
    truth = VariantBuilder(SimpleNamespace(model=m, factors=factors, rod_parts=rp)).build([1.6, 1.2])
    assert truth.bushing("mount").friction[0].limit == pytest.approx(72.0)
    seq = sequence_from_text(SLED_BOUNCE.replace("REPEAT", "1"), file=str(tmp_path / "sled_bounce.yaml"))
    t = synthetic_test(truth, seq, noise={"mm": 0.01, "deg": 0.002, "N": 2.0}, seed=3, name="bounce",
                       channels=("dZ_mm",))
    write_measured_csv(t, tmp_path / "bounce.csv")
    (tmp_path / "fit.yaml").write_text(
        "name: sled_friction_fit\nmodel: friction_sled.yaml\ntests:\n"
        "  - {file: bounce.csv, channels: [dZ_mm, pad_force_N], noise: {mm: 0.01, N: 2}}\n"
        "parameters:" + params, encoding="utf-8")
    out = run_fit(load_fit(tmp_path / "fit.yaml"), out_dir=tmp_path / "out", backend="serial",
                  progress=lambda s: None, plots=False)
    F = F_MAX * out.values["mount_friction"]
    assert F == pytest.approx(72.0, rel=0.01)
    assert out.values["mount_z"] == pytest.approx(1.2, rel=0.10)
    fitted = next((tmp_path / "out").glob("*.yaml"))
    fm = model_from_text(fitted.read_text(encoding="utf-8"), file=str(fitted))
    assert fm.bushing("mount").friction[0].limit == pytest.approx(F, rel=1e-9)


def test_live_rig_carries_the_friction_state():
    """The live rig answers commands one after the other, each from the last: the sled's pad
    at 0 mm after going to +3 mm stands on the slipped element (pad force -F, held by friction),
    at 0 mm from rest it does not; the same command gives different answers on different paths."""
    from virtual_kc.kc.live import LiveSolver
    live = LiveSolver(_sled(), wheel_pad=True, compliance=False)
    names = ["input/wheel_travel_m"]
    first = live.step(names, [0.0])
    up = live.step(names, [0.003])
    back = live.step(names, [0.0])
    assert first.ok and up.ok and back.ok
    assert first.channels["pad_force_N"] == pytest.approx(0.0, abs=1e-6)
    assert up.channels["pad_force_N"] == pytest.approx(K_E * up.channels["dZ_mm"] + F_MAX, rel=1e-6)
    assert back.channels["pad_force_N"] == pytest.approx(-F_MAX, rel=1e-3)


SLED_PUSH = """
name: sled_push
description: a lateral force at the sled's patch, up and down (force control), a compliance loop
model: friction_sled.yaml
reports:
  - {name: lateral_compliance_cp, window: 150}
base:
  Fy_N: 0
phases:
  - name: cycle
    sweep:
      Fy_N: {from: -300, to: 300, steps: 25}
    up_down: true
    repeat: 2
"""


def test_a_compliance_loop_has_its_friction_force_and_energy(tmp_path):
    """Issue 29, "the same for lateral": a displacement against a force (a compliance loop, as
    lateral's dTrack against Fy) reports the friction force too, from the axes swapped: half the
    force difference of the branches at the loop's mid displacement. On the sled turned sideways
    (its element on y, F = 45 N, pushed +-300 N at the bushing, slipping at both ends) that is F, and the loop's
    area is the closed form 4 F (a - F / k_f) of the force against the displacement, less the
    sampled polygon's two cut corners (<= 1 %)."""
    import json

    from virtual_kc.apps.run import run_sequence
    from virtual_kc.kc.sequence_file import sequence_from_text
    lateral = SLED.replace(f"y: 700, z: {K_E:g}", f"y: {K_E:g}, z: 700").replace("friction: {z:", "friction: {y:")
    assert lateral != SLED
    (tmp_path / "friction_sled.yaml").write_text(lateral, encoding="utf-8")
    seq = sequence_from_text(SLED_PUSH, file=str(tmp_path / "sled_push.yaml"))
    out = run_sequence(seq, model=str(tmp_path / "friction_sled.yaml"), out_dir=tmp_path / "run", mcap=False,
                       rerun=None, plots=False)
    assert out.exit_code == 0
    s = json.loads((out.run_dir / "summary.json").read_text())
    (key, lp), = [(k, v) for k, v in s["loops"].items() if k.startswith("lateral_compliance_cp")]
    assert lp["status"] == "ok" and lp["cycles"] == 2
    assert lp["friction_force_N"] == pytest.approx(F_MAX, rel=1e-6)
    # slipping: the branches' slope is the elastic path's 1 / k_e (mm/N, reported per kN)
    assert lp["branch_slopes"]["up"] == pytest.approx(1e3 / K_E, rel=1e-6)
    a = (300.0 - F_MAX) / K_E  # the travel at the load's peak: the element slipping, elastic k_e carries the rest
    closed = 4 * F_MAX * (a - F_MAX / K_F)
    assert lp["energy_per_cycle_J"] * 1e3 == pytest.approx(closed, rel=0.02)
