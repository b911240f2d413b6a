"""Friction (Jenkins elements) and the loops it makes: the closed form of one element, steady
loops, energy, zero friction, the bundled friction model (docs/hysteresis.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from virtual_kc.errors import ConfigError
from virtual_kc.model.model import load_model, model_from_text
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
