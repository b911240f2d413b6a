"""Two curve rules the model format states (docs/curves_and_validity.md), pinned down.

1. ``interpolation: smooth``: the slopes at the interior points are PCHIP's (scipy's
   PchipInterpolator gives the same), the slope at each END point is the slope of the end
   segment (its secant), not scipy's three-point end rule; outside the table the curve goes on
   as a straight line at that slope.
2. A rebound stop applies its curve g as ``g(-x)`` of the excess ``x`` beyond its clearance
   (the negative branch of g, as written), not as ``-g(x)``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.model.curves import CurveBank, linear_curve, polynomial_curve, stop_curve, table_curve
from virtual_kc.model.loading import model_from_text
from virtual_kc.resources import resolve_resource

# a table whose end rules differ: scipy's three-point rule gives 2166.7 N/mm at both ends, the
# end segments' slopes are 1666.7 N/mm
PTS = [(-4.0, -6000.0), (-1.0, -1000.0), (0.0, 0.0), (1.0, 1000.0), (4.0, 6000.0)]
U = np.array([p[0] for p in PTS])
F = np.array([p[1] for p in PTS])


def slope(curve, u):
    """Exact slope by the complex step (what the solver's Jacobian uses), right of a knot."""
    bank = CurveBank((curve,))
    u = np.asarray(u, dtype=float)
    return bank.evaluate((u + 1j * 1e-30)[..., None]).imag[..., 0] / 1e-30


def one_sided(curve, u, side, h=1e-7):
    return (curve(u + h) - curve(u)) / h if side > 0 else (curve(u) - curve(u - h)) / h


def test_smooth_table_end_slopes_are_the_end_segments_not_scipys():
    c = table_curve(PTS, "smooth")
    ref = PchipInterpolator(U, F)
    d_ref = ref.derivative()(U)
    end = np.array([(F[1] - F[0]) / (U[1] - U[0]), (F[-1] - F[-2]) / (U[-1] - U[-2])])
    # at the end points, from inside the table and from outside: the end segment's slope
    for u, want in zip((U[0], U[-1]), end):
        for side in (-1, 1):
            assert one_sided(c, u, side) == pytest.approx(want, rel=1e-6)
    assert slope(c, [U[0], U[-1]]) == pytest.approx(end, rel=1e-12)
    # ... which is not scipy's end rule on this table
    assert np.all(np.abs(d_ref[[0, -1]] - end) > 0.2 * end)
    # the interior slopes are PCHIP's, exactly
    np.testing.assert_allclose(slope(c, U[1:-1]), d_ref[1:-1], rtol=1e-12)
    # so the segments between interior points are scipy's curve, the two end segments are not
    inner = np.linspace(U[1], U[-2], 41)
    np.testing.assert_allclose(c(inner), ref(inner), rtol=0, atol=1e-9 * np.abs(F).max())
    first = np.linspace(U[0], U[1], 9)[1:-1]
    assert np.abs(c(first) - ref(first)).max() > 10.0  # N
    # outside the table the end slope continues: a straight line
    for u0, f0, d in ((U[-1], F[-1], end[1]), (U[0], F[0], end[0])):
        for du in (0.5, 3.0, 40.0):
            u = u0 + du * np.sign(u0)
            assert c(u) == pytest.approx(f0 + d * (u - u0), rel=1e-12)
            assert slope(c, u) == pytest.approx(d, rel=1e-12)


def test_smooth_end_slope_rule_on_the_macpherson_top_mount():
    """The bundled MacPherson's top mount (z, a smooth table to +-6 mm): the slope at its end
    points and beyond is the end segment's, 1800 N/mm (scipy's end rule would give 2100)."""
    m = load_model("macpherson.yaml")
    z = m.bushing("strut_top").curves[2]
    pts = [(-6, -9000), (-3, -3600), (0, 0), (3, 3600), (6, 9000)]
    end = (9000 - 3600) / 3
    assert slope(z, [-6.0, 6.0, -9.0, 9.0]) == pytest.approx([end] * 4, rel=1e-12)
    scipy_end = PchipInterpolator(*zip(*pts)).derivative()([-6.0, 6.0])
    assert scipy_end == pytest.approx([2100.0, 2100.0]) and end == 1800.0  # ((2h0 + h1) d0 - h0 d1) / (h0 + h1)
    assert [(lim.kind, lim.lo, lim.hi) for lim in z.limits] == [("table_range", -6.0, 6.0)]


# ------------------------------------------------------------------------------------------------
# Rebound stop: g(-x), not -g(x)
# ------------------------------------------------------------------------------------------------
ASYM = [(-10.0, -3000.0), (0.0, 0.0), (10.0, 1000.0)]  # 300 N/mm in extension, 100 in compression


def test_rebound_stop_applies_g_of_minus_x():
    cl = 20.0
    for g in (table_curve(ASYM, "linear"), polynomial_curve([1000.0, 20.0])):
        stop = stop_curve(g, cl, "rebound")
        for x in (0.5, 5.0, 9.0, 30.0):
            ua = -(cl + x)
            assert stop(ua) == pytest.approx(g(-x), rel=1e-12)
            # not the mirror image -g(x): they differ by the even part of g, 2 * 20 x^2 or 2000 x N here
            assert abs(stop(ua) - (-g(x))) == pytest.approx(abs(g(x) + g(-x)), rel=1e-9) and abs(g(x) + g(-x)) > 5.0
        assert stop(-cl + 1e-9) == 0.0 and stop(0.0) == 0.0 and stop(50.0) == 0.0
    # the bump stop uses the positive branch: g(x) at ua = clearance + x
    bump = stop_curve(table_curve(ASYM, "linear"), cl, "bump")
    assert bump(cl + 5.0) == pytest.approx(500.0) and bump(-cl - 5.0) == 0.0
    # an odd curve gives the same either way
    lin = stop_curve(linear_curve(2000.0), cl, "rebound")
    assert lin(-cl - 5.0) == pytest.approx(-linear_curve(2000.0)(5.0))


def test_rebound_stop_with_an_asymmetric_table_in_a_model():
    """The MacPherson strut with a rebound stop whose table is asymmetric: the strut's axial
    force in rebound, from a solve in displacement control, is spring + preload + g(-x)."""
    text = Path(resolve_resource("macpherson.yaml", "config")).read_text(encoding="utf-8")
    old = "    rebound_stop:\n      clearance_mm: 80\n      curve: {type: linear, rate: 2000}\n"
    assert text.count(old) == 1
    new = ("    rebound_stop:\n      clearance_mm: 80\n"
           "      curve: {type: table, points: [[-10, -3000], [0, 0], [10, 1000]]}\n")
    m = model_from_text(text.replace(old, new), file="macpherson_asym.yaml")
    strut = m.spring_rod("strut")
    g = table_curve(ASYM, "linear")
    for ua in (-85.0, -88.0):
        x = -(ua + 80.0)
        assert strut.axial(ua) == pytest.approx(28.0 * ua + g(-x), rel=1e-12)  # 300 N/mm branch
    from virtual_kc.analysis.validity import step_warnings
    r = solve(m, LoadCase(wheel_travel_mm=-100.0))
    assert r.converged
    st = r.spring_rods["strut"]
    ua = st.axial_deformation_mm
    assert -90.0 < ua < -80.0, ua  # the stop is engaged, inside its table
    x = -(ua + 80.0)
    assert st.axial_force_N == pytest.approx(28.0 * ua + strut.preload_N + 300.0 * -x, rel=1e-9)
    assert not [w for w in step_warnings(m, r) if w.element == "strut"]
    # beyond the table's -10 mm the stop is past its physical travel (ua < -90 mm): flagged
    far = solve(m, LoadCase(wheel_travel_mm=-150.0))
    assert far.converged and far.spring_rods["strut"].axial_deformation_mm < -90.0
    assert [(w.kind, w.limit) for w in step_warnings(m, far) if w.element == "strut"] == [("stop_travel", -90.0)]
