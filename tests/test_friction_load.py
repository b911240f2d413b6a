"""Friction limits that grow with the load (docs/hysteresis.md): a ball joint's ``limit + mu |F| r``,
a strut's ``limit + mu |F_side|``. Closed forms on models written here, the fixed point's
consistency along a path whose normal force changes, config errors, the bundled MacPherson."""
from __future__ import annotations

import numpy as np
import pytest

from virtual_kc.errors import ConfigError
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc.solver import LoadCase, PointLoad, SolverOptions, solve
from virtual_kc.solver import kernel
from virtual_kc.solver.friction import layout_of, limits_at, normal_forces

# A knuckle on one ball joint to the chassis: the joint carries the vertical load P (its force),
# a moment Mz about the joint turns it against the elastic rz rate and a Jenkins element whose
# torque limit is T0 + mu P r.
T0, K_E, K_F, MU, R_MM = 1000.0, 3000.0, 12000.0, 0.1, 20.0  # at P = 2500 N: a 6000 N*mm limit, kinks on steps
JOINT = f"""
name: ball_joint_bench
units: {{length: mm, force: N, moment: N*mm, angle: deg}}
side: left
hardpoints:
  J: [5, 400, 120]
  W: [5, 400, 420]
bodies:
  knuckle: {{points: [J, W], reference: J}}
bushings:
  ball:
    connects: [chassis, knuckle]
    at: J
    stiffness: {{x: 8000, y: 9000, z: 7000, rx: 4.0e6, ry: 5.0e6, rz: {K_E:g}}}
    friction: {{rz: {{limit_Nmm: {T0:g}, rate_Nmm_per_deg: {K_F:g}, mu: {MU:g}, radius_mm: {R_MM:g}}}}}
wheel: {{carrier: knuckle, centre: W, contact_patch: J}}
"""


def _joint(text=JOINT):
    return model_from_text(text, file="ball_joint_bench.yaml")


def _load(P, M):
    return LoadCase(loads=(PointLoad("knuckle", "J", (0.0, 0.0, float(P)), (0.0, 0.0, float(M))),))


def _run(m, path, options=SolverOptions()):
    out, prev = [], None
    for P, M in path:
        r = solve(m, _load(P, M), start=prev, options=options)
        assert r.converged, r.message
        out.append(r)
        prev = r
    return out


def _jenkins_loop(u_peak_force, k_e, k_f, F, x, direction):
    """The steady loop of an elastic rate k_e in parallel with a Jenkins element (k_f, F), cycled
    between -+ the input u_peak_force: the deflection at input x on the down or up branch."""
    a = (u_peak_force - F) / k_e
    s = 1.0 if direction == "down" else -1.0
    stick_end = s * (u_peak_force - 2 * F * (k_e + k_f) / k_f)
    if s * x >= s * stick_end:
        return s * a - s * (u_peak_force - s * x) / (k_e + k_f)
    return (x + s * F) / k_e


M0, DM, P_JOINT = 10000.0, 1000.0, 2500.0
M_UP = np.arange(-M0, M0 + DM / 2, DM)
M_DOWN = M_UP[::-1]


@pytest.mark.parametrize("compiled", [True, False])
def test_ball_joint_loop_has_the_limit_of_its_force(compiled):
    """At a constant joint force P the torque limit is T0 + mu P r, and the loop of Mz against the
    rotation is the Jenkins closed form with that limit, to 1e-9; over the closed cycle the work of
    Mz equals the energy dissipated (1e-6 relative)."""
    if compiled and not kernel.AVAILABLE:
        pytest.skip("numba not installed")
    F = T0 + MU * R_MM * P_JOINT
    lead = [(P_JOINT, v) for v in np.arange(0.0, M0 + DM / 2, DM)]
    cyc = [(P_JOINT, v) for v in np.concatenate([M_DOWN[1:], M_UP[1:]])]
    res = _run(_joint(), lead + cyc + cyc, SolverOptions(compiled=compiled))
    q = np.array([r.bushings["ball"].deformation_local[5] for r in res])
    assert [float(r.friction.limit[0]) for r in res] == pytest.approx([F] * len(res), rel=1e-12)
    n0, nd = len(lead), len(M_DOWN)
    last = q[n0 + len(cyc) - 1:]  # the second cycle, from the peak
    for x, v in zip(M_DOWN, last[:nd]):
        assert v == pytest.approx(_jenkins_loop(M0, K_E, K_F, F, x, "down"), abs=1e-9)
    for x, v in zip(M_UP, last[nd - 1:]):
        assert v == pytest.approx(_jenkins_loop(M0, K_E, K_F, F, x, "up"), abs=1e-9)
    i, j = n0 + len(cyc) - 1, len(res) - 1
    Ms = np.array([p[1] for p in (lead + cyc + cyc)])[i: j + 1]
    work = float(np.sum(0.5 * (Ms[1:] + Ms[:-1]) * np.diff(q[i: j + 1]))) * np.pi / 180.0
    dissipated = res[j].friction.dissipated_Nmm - res[i].friction.dissipated_Nmm
    a = (M0 - F) / K_E
    assert dissipated == pytest.approx(4 * F * (a - F / K_F) * np.pi / 180.0, rel=1e-9)
    assert work == pytest.approx(dissipated, rel=1e-6)


def test_the_limit_follows_the_joint_force_along_the_path():
    """The joint force changes with every step (P and Mz together): each converged step's limit is
    the one of its own joint force (the fixed point, to the solver's moment tolerance); a slipping
    element carries exactly its limit; a joint that slipped locks when its force grows."""
    m = _joint()
    fl = layout_of(m)
    assert fl.force_dependent
    path = [(P, 4.0 * P) for P in np.arange(0.0, 3001.0, 250.0)] + [(3000.0 - dp, 12000.0) for dp in (0, 500, 1000)] \
        + [(P, 12000.0) for P in (4000.0, 6000.0)]
    res = _run(m, path)
    for r in res:
        lim = limits_at(fl, m, r.details)
        assert np.abs(r.friction_start.limit - lim).max() <= r.tol_Nmm
        jf = np.linalg.norm(r.bushings["ball"].force_local_N)
        assert float(lim[0]) == pytest.approx(T0 + MU * R_MM * jf, rel=1e-12)
        u = r.bushings["ball"].deformation_local[5]
        f = float(r.friction_start.forces([u])[0])
        assert abs(f) <= r.friction_start.limit[0] * (1 + 1e-12)
    # rising along P = Mz / 4: the element slips at its (growing) limit at every step beyond sticking
    r = res[12]  # P = 3000, Mz = 12000
    u = r.bushings["ball"].deformation_local[5]
    assert float(r.friction_start.forces([u])[0]) == pytest.approx(T0 + MU * R_MM * 3000.0, rel=1e-9)
    # the torque held, the joint force falls: the limit falls below the friction torque, it slips
    assert res[14].friction.slider[0] > res[12].friction.slider[0]
    # the torque held, the joint force grows past its earlier value: the joint locks (no further slip)
    assert res[-1].friction.slider[0] == res[-2].friction.slider[0] == res[-3].friction.slider[0]
    assert res[-1].bushings["ball"].deformation_local[5] == pytest.approx(res[-3].bushings["ball"].deformation_local[5],
                                                                          abs=1e-9)
    # the fixed point costs a few extra Newton iterations at most
    assert max(r.iterations for r in res) <= 12


# A strut (spring rod) clamped in a stiff top mount, its lower end carrying a carrier: a side force
# S across the rod and an axial force cycled along it. The rod's friction limit is F0 + mu S.
F0, MU_S, K_SPRING, K_ROD_F, S_SIDE = 60.0, 0.06, 30.0, 2000.0, 1500.0
STRUT = f"""
name: strut_bench
units: {{length: mm, force: N, moment: N*mm, angle: deg}}
side: left
hardpoints:
  top: [-20, 520, 700]
  low: [-20, 520, 300]
  hub: [-20, 600, 300]
  patch: [-20, 600, 0]
bodies:
  carrier: {{points: [low, hub, patch], reference: low}}
spring_rods:
  damper:
    role: strut
    ends: [top, low]
    axial: {{type: linear, rate: {K_SPRING:g}}}
    friction: {{limit_N: {F0:g}, rate_N_per_mm: {K_ROD_F:g}, mu: {MU_S:g}}}
bushings:
  top_mount: {{connects: [chassis, damper], at: top, stiffness: {{x: 1.0e7, y: 1.0e7, z: 1.0e7, rx: 1.0e11, ry: 1.0e11, rz: 1.0e11}}}}
  clamp: {{connects: [damper, carrier], at: low, stiffness: {{x: 1.0e7, y: 1.0e7, z: 1.0e7, rx: 1.0e11, ry: 1.0e11, rz: 1.0e11}}}}
wheel: {{carrier: carrier, centre: hub, contact_patch: patch}}
"""


def test_strut_friction_grows_with_its_side_load():
    """The axial loop of the strut under a constant side force S: the Jenkins closed form with
    the limit F0 + mu S, to the solver's force tolerance (over the spring's rate, in mm)."""
    m = model_from_text(STRUT, file="strut_bench.yaml")
    fl = layout_of(m)
    assert fl.names == ("damper.axial",) and fl.force_dependent
    A = 600.0
    up = np.arange(-A, A + 1, 50.0)
    path = list(np.arange(0.0, A + 1, 50.0)) + list(up[::-1][1:]) + list(up[1:]) + list(up[::-1][1:]) + list(up[1:])
    out, prev = [], None
    for Fz in path:
        prev = solve(m, LoadCase(loads=(PointLoad("carrier", "low", (0.0, S_SIDE, float(Fz))),)), start=prev)
        assert prev.converged, prev.message
        out.append(prev)
    F = F0 + MU_S * S_SIDE
    side = normal_forces(fl, m, out[-1].details)[0]
    assert side == pytest.approx(S_SIDE, rel=1e-6)
    assert float(out[-1].friction_start.limit[0]) == pytest.approx(F, rel=1e-6)
    ua = np.array([r.spring_rods["damper"].axial_deformation_mm for r in out])
    nd = len(up)
    tail = ua[-(2 * nd - 1):]
    tol_mm = 2 * max(r.tol_N for r in out) / K_SPRING  # the limit and the balance, each to tol_N
    for x, v in zip(up[::-1], tail[:nd]):
        assert v == pytest.approx(_jenkins_loop(A, K_SPRING, K_ROD_F, F, x, "down"), abs=tol_mm)
    for x, v in zip(up, tail[nd - 1:]):
        assert v == pytest.approx(_jenkins_loop(A, K_SPRING, K_ROD_F, F, x, "up"), abs=tol_mm)
    # without the side force the limit is F0
    r0 = solve(m, LoadCase(loads=(PointLoad("carrier", "low", (0.0, 0.0, 100.0)),)))
    assert float(r0.friction_start.limit[0]) == pytest.approx(F0, abs=1e-6)


def test_force_dependent_friction_config_errors_name_the_field():
    bad_radius = JOINT.replace(f", radius_mm: {R_MM:g}", "")
    with pytest.raises(ConfigError) as e:
        _joint(bad_radius)
    assert "bushings.ball.friction.rz.radius_mm" in str(e.value) and "ball_joint_bench.yaml" in str(e.value)
    neg = JOINT.replace(f"mu: {MU:g}", "mu: -0.1")
    with pytest.raises(ConfigError) as e:
        _joint(neg)
    assert "bushings.ball.friction.rz.mu" in str(e.value)
    on_translation = JOINT.replace("friction: {rz: {", "friction: {z: {limit_N: 10, rate_N_per_mm: 100, mu: 0.1}, rx: {")
    with pytest.raises(ConfigError) as e:
        _joint(on_translation)
    assert "bushings.ball.friction.z" in str(e.value) and "mu" in str(e.value)


def test_constant_limits_keep_the_single_solve():
    """A model whose limits do not grow (mu absent or 0) solves once per step, as before: the
    same state and iterations as without the mu field."""
    plain = _joint(JOINT.replace(f", mu: {MU:g}, radius_mm: {R_MM:g}", ""))
    zero = _joint(JOINT.replace(f"mu: {MU:g}", "mu: 0"))
    assert not layout_of(plain).force_dependent and not layout_of(zero).force_dependent
    a, b = _run(plain, [(2000.0, 5000.0), (2000.0, -3000.0)]), _run(zero, [(2000.0, 5000.0), (2000.0, -3000.0)])
    for ra, rb in zip(a, b):
        assert np.array_equal(ra.x, rb.x) and ra.iterations == rb.iterations


def test_bundled_macpherson_strut_and_ball_joint_limits_follow_the_load():
    """macpherson_friction.yaml: at the static wheel load the strut's limit is 60 N + 0.06 of its
    side load and the ball joint's 0.5 N*m + 0.04 |F| 14 mm; a lateral force raises both."""
    m = load_model("macpherson_friction.yaml")
    fl = layout_of(m)
    assert fl.force_dependent
    r = solve(m, LoadCase.at_wheel(m, (0.0, 0.0, 4709.0)))
    nf = normal_forces(fl, m, r.details)
    lim = r.friction_start.limit
    i_strut = fl.names.index("strut.axial")
    assert lim[i_strut] == pytest.approx(60.0 + 0.06 * nf[i_strut], abs=r.tol_N)
    assert 90.0 < lim[i_strut] < 110.0  # about the constant 100 N the file had before
    i_ball = fl.names.index("LCA_ball.rx")
    assert lim[i_ball] == pytest.approx(500.0 + 0.04 * 14.0 * nf[i_ball], abs=r.tol_Nmm)
    lat = solve(m, LoadCase.at_wheel(m, (0.0, 4000.0, 4709.0)), start=r)
    assert lat.friction_start.limit[i_strut] > 1.4 * lim[i_strut]
    assert lat.friction_start.limit[i_ball] > 2.0 * lim[i_ball]
