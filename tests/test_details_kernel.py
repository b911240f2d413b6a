"""The compiled SolveResult.details (virtual_kc/solver/details_kernel.py) computes the same
entries as the numpy reference, evaluate(..., details=True), and they describe an equilibrium."""
import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.resources import bundled_names
from virtual_kc.solver import details_kernel, kernel
from virtual_kc.solver.loads import wheel_load
from virtual_kc.model.equations import Action, evaluate

pytestmark = pytest.mark.skipif(not details_kernel.AVAILABLE, reason="numba is not installed")


def _states(m):
    """(label, state, action): the design position with nothing applied, the static wheel load and
    a loaded state (forces and moments on every wheel, rack travel, wheel pads holding 5 mm)."""
    static = solve(m, LoadCase(loads=tuple(wheel_load(w, (0, 0, 4709)) for w in m.wheels)))
    loaded = solve(m, LoadCase(loads=tuple(wheel_load(w, (1000, -3000 * w.side_sign, 5000), (1e4, 2e4, 3e4))
                                           for w in m.wheels), rack_mm=3.0, wheel_travel_mm=5.0))
    braking = solve(m, LoadCase(loads=tuple(wheel_load(w, (-2500, 0, 4709), at="centre") for w in m.wheels),
                                rack_mm=-2.0))
    assert static.converged and loaded.converged and braking.converged
    return [("design", np.zeros(m.n_unknowns), Action()), ("static", static.x, static.action),
            ("loaded", loaded.x, loaded.action), ("braking", braking.x, braking.action)]


@pytest.mark.parametrize("name", bundled_names("config"))
def test_compiled_details_match_the_numpy_reference(name):
    m = load_model(name)
    for label, x, action in _states(m):
        ref = evaluate(m, x[None, :], action, details=True)[1]
        new = details_kernel.details(m, x, action)
        assert list(new) == list(ref), label
        for k, a in ref.items():
            b = new[k]
            if a is None:  # no wheel pad: no actuator force
                assert b is None, (label, k)
                continue
            assert b.shape == a.shape and b.dtype == a.dtype, (label, k, b.shape, a.shape, b.dtype)
            # rounding: a few units in the last place of the positions (~1e3 mm), amplified by
            # the differences (deflections) and the stiffnesses downstream; a wheel pad's force is
            # its rate (1e6 N/mm) times such a difference
            scale = max(float(np.abs(a).max()), 1.0)
            atol = 1e-10 * scale
            if k == "act_force_N":
                atol = max(atol, 1e-15 * float(action.act_rate_N_per_mm.max()) * m.layout.size_mm)
            elif k in ("f_loc", "Fg", "Mg", "W_ground", "W_rack"):  # zero at the design state, up to
                atol = max(atol, 1e-6)  # 1e-15 deg of rounding times a rotary rate of ~1e6 N*mm/deg
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=atol, err_msg=f"{name} {label} {k}")


@pytest.mark.parametrize("name", ["double_wishbone.yaml", "macpherson_axle.yaml", "pushrod_double_wishbone.yaml"])
def test_compiled_details_are_in_equilibrium(name):
    """Each body's bushing forces (from the compiled Fg, +Fg on side A, -Fg on side B), applied
    loads and wheel-pad forces sum to zero; globally, the compiled chassis load balances the loads
    applied (SolveResult.equilibrium_error uses the compiled details)."""
    m = load_model(name)
    L = m.layout
    r = solve(m, LoadCase(loads=tuple(wheel_load(w, (-1500, 2000 * w.side_sign, 4709), (0, 0, 2e4))
                                      for w in m.wheels), rack_mm=2.0, wheel_travel_mm=8.0))
    assert r.converged
    det = r.details
    assert det["Fg"] is details_kernel.details(m, r.x, r.action)["Fg"] or np.array_equal(
        det["Fg"], details_kernel.details(m, r.x, r.action)["Fg"])
    F = np.zeros((L.n_entities + 2, 3))
    for k in range(len(m.bushings)):
        eA, eB = L.side_entity[k]
        F[eA] += det["Fg"][0, k]
        F[eB] -= det["Fg"][0, k]
    a = r.action
    for e, f in zip(a.load_entity, a.load_force_N):
        F[e] += f
    for j, (e, n) in enumerate(zip(a.act_entity, a.act_dir)):
        F[e] += det["act_force_N"][0, j] * n
    assert np.abs(F[:L.n_entities]).max() <= 1.1 * r.tol_N
    # every pad holds its wheel's contact patch within (its force / its rate) of the target
    assert np.all(det["act_force_N"][0] > 0)
    assert r.equilibrium_error() < 1e-6
    np.testing.assert_allclose(r.chassis_load[:3], r.applied_load[:3], atol=1e-6 * np.abs(r.applied_load[:3]).max())


def test_solve_result_uses_the_compiled_details(monkeypatch):
    m = load_model("double_wishbone.yaml")
    calls = []
    real = details_kernel.details
    monkeypatch.setattr(details_kernel, "details", lambda *a: calls.append(1) or real(*a))
    r = solve(m, LoadCase.at_wheel(m, (0, 1000, 4709)))
    assert r.channels["dToe_deg"] != 0.0 and calls == [1]
    # without numba the numpy reference serves, with the same channels to rounding
    monkeypatch.setattr(details_kernel, "AVAILABLE", False)
    r2 = solve(m, LoadCase.at_wheel(m, (0, 1000, 4709)))
    assert calls == [1]
    for k, v in r.kc_channels.items():
        assert r2.kc_channels[k] == pytest.approx(v, rel=1e-12, abs=1e-9), k
    np.testing.assert_allclose(r.applied_load, r2.applied_load, rtol=1e-12, atol=1e-9)
    assert r.applied_load[1] == 1000.0 and r.applied_load[2] == 4709.0
    assert list(r.hardpoints_mm) == list(r2.hardpoints_mm)
    for k, v in r.hardpoints_mm.items():
        np.testing.assert_allclose(v, r2.hardpoints_mm[k], rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", ["double_wishbone.yaml", "multilink_5link_axle.yaml"])
def test_deformed_hardpoints_are_the_design_ones_at_rest_and_move_rigidly(name):
    """At the design position every deformed hardpoint is its design position; under load, the
    points of a rigid body keep their distances and a spring rod's ends are its deformation
    closer (the hardpoint layout cached per model)."""
    m = load_model(name)
    rest = solve(m, LoadCase.zero())
    assert rest.converged
    for key, p in rest.hardpoints_mm.items():
        np.testing.assert_allclose(p, m.hardpoints[key.split("/", 1)[1]], atol=1e-9)
    r = solve(m, LoadCase(loads=tuple(wheel_load(w, (2000, 3000, 6000)) for w in m.wheels)))
    hp = r.hardpoints_mm
    rods = {s.name: s for s in m.spring_rods}
    for ent in m.entities:
        pts = [np.asarray(hp[f"{ent.name}/{p}"]) for p in ent.points]
        des = [np.asarray(m.hardpoints[p]) for p in ent.points]
        if ent.name in rods:
            rod = rods[ent.name]
            a, b = (ent.points.index(e) for e in rod.ends)
            ua = r.spring_rods[rod.name].axial_deformation_mm
            assert np.linalg.norm(pts[b] - pts[a]) == pytest.approx(rod.length_mm - ua, abs=1e-9)
            continue
        for i in range(len(pts)):
            for j in range(i):
                assert np.linalg.norm(pts[i] - pts[j]) == pytest.approx(np.linalg.norm(des[i] - des[j]), abs=1e-9)


def test_the_kernel_helpers_it_inlines_are_unchanged():
    """numba's cache of details_kernel does not see changes in kernel.py: if this fails, check
    details_kernel against the new helpers and update KERNEL_HELPERS_SHA256 (which changes
    details_kernel.py and so invalidates its cache)."""
    assert details_kernel.helpers_digest() == details_kernel.KERNEL_HELPERS_SHA256


def test_kernel_cache_knows_the_details_kernel():
    from virtual_kc.apps import kernel_cache
    compiled_here = {"details_kernel", "applied_load_kernel"}
    assert compiled_here <= set(kernel_cache.ENTRY_POINTS)
    found = set(kernel_cache._dispatchers())
    assert set(kernel_cache.ENTRY_POINTS) <= found
    assert compiled_here <= found - set(vars(kernel))
