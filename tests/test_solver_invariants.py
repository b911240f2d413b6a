"""Physics invariants of the solver, on every bundled suspension."""
import numpy as np
import pytest

from virtual_kc import LoadCase, SolverOptions, load_model, solve
from virtual_kc.resources import bundled_names
from virtual_kc.solver.friction import layout_of as friction_layout

MODELS = bundled_names("config")


@pytest.fixture(scope="module", params=MODELS)
def model(request):
    return load_model(request.param)


def test_bundled_models_found():
    assert {"double_wishbone.yaml", "double_wishbone_nonlinear.yaml", "macpherson.yaml", "macpherson_right.yaml",
            "multilink_5link.yaml", "integral_link.yaml", "twist_beam_axle.yaml"} <= set(MODELS)


def test_zero_load_gives_zero_displacement(model):
    r = solve(model, LoadCase.zero())
    assert r.converged and r.iterations == 0
    assert np.abs(r.x).max() == 0.0
    for w in model.wheels:  # every wheel of an axle
        for k in ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg"):
            assert r.channels[model.channel_prefix(w) + k] == 0.0


def _ch(model, r, k):
    """Channel ``k`` of the model's first wheel (the one ``LoadCase.at_wheel`` loads)."""
    return r.channels[model.channel_prefix(model.wheel) + k]


def _static(model):
    return LoadCase.at_wheel(model, (0, 0, 4709))


def test_global_equilibrium(model):
    """The chassis reactions balance the applied loads (forces and moments about the origin)."""
    r = solve(model, LoadCase.at_wheel(model, (-2000, 1500 * model.side_sign, 4709), (0, 0, 50e3)))
    assert r.converged, r.message
    assert r.equilibrium_error() < 1e-6
    np.testing.assert_allclose(r.chassis_load[:3], [-2000, 1500 * model.side_sign, 4709], atol=1e-3)


def test_small_loads_are_linear(model):
    """About the static state, responses to +F, 2F and -F are proportional to the load."""
    if friction_layout(model) is not None:
        pytest.skip("friction elements stick one way and slip the other: not linear about a loaded state "
                    "(tests/test_friction.py checks their branches)")
    base = solve(model, _static(model))
    ch = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")
    def delta(fy, fx):
        r = solve(model, LoadCase.at_wheel(model, (fx, fy, 4709)), start=base)
        assert r.converged
        return np.array([_ch(model, r, c) - _ch(model, base, c) for c in ch])
    d1 = delta(5.0, 3.0)
    d2 = delta(10.0, 6.0)
    dm = delta(-5.0, -3.0)
    scale = np.abs(d1).max()
    assert scale > 1e-5
    np.testing.assert_allclose(d2, 2 * d1, atol=2e-3 * scale)
    np.testing.assert_allclose(dm, -d1, atol=2e-3 * scale)


def test_result_does_not_depend_on_load_steps(model):
    load = LoadCase.at_wheel(model, (-2500, 2500 * model.side_sign, 5400), (0, 0, 40e3))
    ref = solve(model, load, options=SolverOptions(load_steps=1))
    for n in (3, 7):
        r = solve(model, load, options=SolverOptions(load_steps=n))
        assert r.converged and r.substeps >= n
        np.testing.assert_allclose(r.x, ref.x, atol=1e-6, rtol=1e-6)


def test_rigid_link_limit(model):
    """Translational bushing stiffness x 10,000 (and rigid link rods): every link keeps its length
    within 1e-3 mm over +/-50 mm of wheel travel."""
    stiff = model.with_translational_scale(1e4)
    beam_segments = {seg for bm in stiff.beams for seg in bm.segments}
    for rod in stiff.spring_rods:
        if rod.role != "spring" and rod.role != "strut":
            stiff = stiff.with_rod_axial_scale(1e4, rod.name)
    prev = None
    for z in (0.0, 25.0, 50.0, 25.0, 0.0, -25.0, -50.0):
        r = solve(stiff, LoadCase(wheel_travel_mm=z), start=prev)
        assert r.converged, (z, r.message)
        # the pad holds the contact patch (the wheel centre follows it within the camber change
        # times the patch's lateral offset from the centre: 0.4 mm on the cambered corner)
        cp = r.wheel_states[stiff.wheel.name].contact_patch_mm[2] - stiff.hardpoints[stiff.wheel.contact_patch][2]
        assert abs(cp - z) < 0.2
        x = r.details["x"][0]  # (bushing, side, xyz) attachment points as solved
        for ent in stiff.entities:
            rod = next((s for s in stiff.spring_rods if s.name == ent.name), None)
            if rod is not None and rod.role in ("spring", "strut"):
                continue  # a spring is meant to change length
            ks = [k for k, b in enumerate(stiff.bushings) if ent.name in (b.side_a, b.side_b)
                  and b.name not in beam_segments]  # a beam (twist beam) is structure meant to deform
            for i in ks:
                for j in ks:
                    if j <= i:
                        continue
                    bi, bj = stiff.bushings[i], stiff.bushings[j]
                    # measured on the parts the link attaches to, i.e. across both bushings:
                    # the link itself is rigid, so only the two bushing deflections count
                    pi = x[i, 0 if bi.side_b == ent.name else 1]
                    pj = x[j, 0 if bj.side_b == ent.name else 1]
                    length = np.linalg.norm(pi - pj)
                    design = np.linalg.norm(bi.position_mm - bj.position_mm)
                    assert abs(length - design) < 1e-3, (
                        ent.name, bi.name, bj.name, z, length - design)
        prev = r


def test_right_side_mirror():
    """The right-side MacPherson under mirrored loads gives mirrored results."""
    left, right = load_model("macpherson.yaml"), load_model("macpherson_right.yaml")
    a = solve(left, LoadCase.at_wheel(left, (1500, -3000, 4709), (100e3, 200e3, 50e3), rack_mm=5))
    b = solve(right, LoadCase.at_wheel(right, (1500, 3000, 4709), (-100e3, 200e3, -50e3), rack_mm=-5))
    assert a.converged and b.converged
    for k in ("dX_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg", "dTrack_mm"):
        assert a.channels[k] == pytest.approx(b.channels[k], abs=1e-9)
    assert a.channels["dY_mm"] == pytest.approx(-b.channels["dY_mm"], abs=1e-9)
    assert abs(a.channels["dToe_deg"]) > 0.1  # the comparison is not trivially zero


def test_toe_in_and_camber_sign_conventions():
    """Left paper wheel: lateral force towards the car (−Y) at the patch tips the top outward
    (positive camber) and rack travel to −Y steers the front of the wheel inward (toe-in)."""
    m = load_model("double_wishbone.yaml")
    r = solve(m, LoadCase.at_wheel(m, (0, -3000, 0), preload_factor=0.0))
    assert r.channels["dCamber_deg"] > 0
    r = solve(m, LoadCase(rack_mm=-5.0, preload_factor=0.0))
    assert r.channels["dToe_deg"] > 0


def test_nonlinear_n8_ramp():
    """Fig. 14: case N8 from 10 % to 100 % (preload and rack ramped too) converges on the nonlinear
    model, and the linear-to-nonlinear difference grows with the load: below 0.1 mm of dZ at 10 %,
    over 50 mm at 100 % (the fifth-degree bushing terms stiffen the suspension as the load grows)."""
    lin, nl = load_model("double_wishbone.yaml"), load_model("double_wishbone_nonlinear.yaml")
    diffs = []
    prev_l = prev_n = None
    for f in np.linspace(0.1, 1.0, 10):
        lc = lambda m: LoadCase.at_wheel(m, (-4080.96 * f, -4630 * f, 8009 * f), (0, 0, 92.6e3 * f),
                                         rack_mm=-20 * f, preload_factor=f)
        rl = solve(lin, lc(lin), start=prev_l)
        rn = solve(nl, lc(nl), start=prev_n)
        assert rl.converged and rn.converged
        diffs.append(abs(rl.channels["dZ_mm"] - rn.channels["dZ_mm"]))
        prev_l, prev_n = rl, rn
    assert diffs[0] < 0.1
    assert diffs[-1] > 50
    assert all(b >= a - 1e-9 for a, b in zip(diffs, diffs[1:]))
    # the spring stays short of its 40 mm bump-stop clearance: the stiffening is the bushings' 5th-degree term
    assert rn.spring_rods["spring"].axial_deformation_mm < 40


def test_compliance_matrix_against_finite_differences():
    from virtual_kc.analysis.compliance import wheel_centre_compliance
    from virtual_kc import PointLoad
    m = load_model("double_wishbone_nonlinear.yaml")
    def lc(W):
        return LoadCase(loads=(PointLoad("upright", "CP", (0, -3000, 4709)),
                               PointLoad("upright", "WC", tuple(W[:3]), tuple(W[3:]))))
    r0 = solve(m, lc(np.zeros(6)))
    C = wheel_centre_compliance(r0)
    def q(r):
        return np.r_[r.wheel_centre_mm, np.rad2deg(r.wheel_angles_rad)]
    FD = np.zeros((6, 6))
    for j, d in enumerate([1, 1, 1, 1000, 1000, 1000]):
        Wp = np.zeros(6); Wp[j] = d
        FD[:, j] = (q(solve(m, lc(Wp), start=r0)) - q(solve(m, lc(-Wp), start=r0))) / (2 * d)
    np.testing.assert_allclose(C, FD, atol=1e-6 * np.abs(C).max())
    assert C[2, 2] > 0.01  # vertical compliance (mm/N) of the spring path



def test_warm_start_from_another_model_ramps_its_residual_away():
    """A sensitivity study warm-starts each variant from its neighbour: the neighbour's state is
    not in equilibrium in the new model, and the homotopy must still reach the cold answer."""
    m = load_model("double_wishbone.yaml")
    stiffer = m.with_rod_axial_scale(2.0, "spring")
    lc = LoadCase(wheel_travel_mm=20.0)
    warm = solve(stiffer, lc, start=solve(m, lc))
    cold = solve(stiffer, lc)
    assert warm.converged and cold.converged
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-8)
    assert warm.channels["pad_force_N"] > solve(m, lc).channels["pad_force_N"] + 100


def test_a_load_beyond_capacity_is_reported_not_raised():
    """The linear double wishbone cannot carry 36 kN sideways (a limit point near 34 kN): the
    solve returns converged=False with how far it got, the residual in N and N*mm and the
    dominant equations, and the returned state is the last converged one (in equilibrium)."""
    m = load_model("double_wishbone.yaml")
    r = solve(m, LoadCase.at_wheel(m, (0, -36000, 4709)))
    assert not r.converged
    assert 0.5 < r.load_fraction < 1.0
    assert "reached" in r.message and " N and " in r.message and "N*mm" in r.message
    label, value = r.dominant_equations(1)[0]
    assert label in r.message and ("balance" in label)
    assert r.residual_N > r.tol_N or r.residual_Nmm > r.tol_Nmm
    assert r.equilibrium_error() < 1e-6  # the partial state itself is a valid equilibrium


def test_equilibrium_check_allows_the_solvers_own_tolerance_not_more():
    """Nothing applied and no spring preload, reached from a loaded state: the converged state's
    chassis reactions are the sum of the bodies' residual balances (a few 1e-6 N), which the
    relative check (1e-6 of a 1 N floor) would call a failure; ``balanced`` allows exactly what
    the solver's tolerance leaves. A mismatch beyond that still fails."""
    from virtual_kc.kc.stream import EQUILIBRIUM_TOLERANCE, step_record
    from virtual_kc.solver.loads import LoadCase as LC
    m = load_model("double_wishbone.yaml")
    opt = SolverOptions(tol_N=1e-3, tol_Nmm=0.1)
    loaded = solve(m, LC.at_wheel(m, (1500.0, 3000.0, 2000.0), preload_factor=0.0), options=opt)
    r = solve(m, LC(preload_factor=0.0), start=loaded, options=opt)
    assert r.converged and not np.any(r.applied_load)
    eq = r.equilibrium_error()
    assert EQUILIBRIUM_TOLERANCE < eq < 1e-3  # the relative measure alone would reject it
    assert np.abs(r.chassis_load[:3]).max() <= m.layout.n_entities * r.tol_N
    assert r.balanced(EQUILIBRIUM_TOLERANCE)
    assert step_record(0, "zero", "p", {}, r).converged
    # a reaction wrong by more than the residuals allow is still caught
    r.__dict__["chassis_load"] = r.chassis_load + np.array([0.0, 0.0, 3 * m.layout.n_entities * r.tol_N, 0, 0, 0])
    assert not r.balanced(EQUILIBRIUM_TOLERANCE)
    assert not step_record(0, "zero", "p", {}, r).converged
