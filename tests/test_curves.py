"""Unit tests of virtual_kc/model/curves.py: the force-deflection characteristics.

Every characteristic is compiled into one piecewise polynomial; these tests check each form
against its closed-form definition, the vectorised CurveBank against Curve.__call__, and the
complex-step slope (what the solver's Jacobian uses) against finite differences.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from virtual_kc.errors import ConfigError
from virtual_kc.model.curves import (BALL_JOINT_ROTATION_Nmm_per_deg, DEGREE, RIGID_ROTATION_Nmm_per_deg,
                                     RIGID_TRANSLATION_N_per_mm, Curve, CurveBank, add_curves, linear_curve,
                                     parse_curve, polynomial_curve, stop_curve, table_curve, with_clearance)
from virtual_kc.model.yamlio import Field

U = np.linspace(-60.0, 60.0, 241)  # mm or deg, with every knot used below inside
SETTINGS = settings(max_examples=80, deadline=None)


def parse(spec, unit="N/mm"):
    return parse_curve(Field(spec, "curve.yaml", 7, "bushings.B.stiffness.x"), unit)


def fd_slope(c: Curve, u, h=1e-5):
    return (np.asarray(c(u + h)) - np.asarray(c(u - h))) / (2 * h)


def cs_slope(bank: CurveBank, u, h=1e-30):
    """Complex-step derivative of every curve of the bank at u (shape (..., C))."""
    return bank.evaluate(np.asarray(u, dtype=complex) + 1j * h).imag / h


# ------------------------------------------------------------------------------------------------
# Linear, polynomial, Eq. 90
# ------------------------------------------------------------------------------------------------
def test_linear():
    c = linear_curve(60.0)
    np.testing.assert_allclose(c(U), 60.0 * U, rtol=0, atol=1e-9)
    assert c(0.0) == 0.0 and isinstance(c(2.5), float) and c(2.5) == 150.0
    assert c.slope_at_zero() == pytest.approx(60.0)
    assert parse(60)(1.5) == parse({"type": "linear", "rate": 60})(1.5) == 90.0


def test_shorthand_rates():
    assert RIGID_TRANSLATION_N_per_mm == 1e5 and RIGID_ROTATION_Nmm_per_deg == 1e7
    assert BALL_JOINT_ROTATION_Nmm_per_deg == 100.0


def test_polynomial():
    coeffs = [150.0, -2.0, 0.5, 0.0, 0.05]  # c1..c5 of F = c1 u + c2 u^2 + ...
    c = polynomial_curve(coeffs)
    want = sum(ci * U ** (i + 1) for i, ci in enumerate(coeffs))
    np.testing.assert_allclose(c(U), want, rtol=1e-12, atol=1e-9)
    assert c(0.0) == 0.0, "no constant term: F(0) = 0"
    assert len(c.segments[0].coeffs) == DEGREE + 1
    p = parse({"type": "polynomial", "coefficients": [150, 0, 0, 0, 0.05]})
    np.testing.assert_allclose(p(U), 150 * U + 0.05 * U ** 5, rtol=1e-12)
    short = parse({"type": "polynomial", "coefficients": [60]})
    np.testing.assert_allclose(short(U), 60 * U)


@pytest.mark.parametrize("cy, rotational", [(1.0, False), (2.0, False), (3.0, False), (1.5, True), (30.0, True)])
def test_magri_is_eq_90(cy, rotational):
    """Eq. 90: Fb = (ub*cx)^5 + 1000*cx*ub*cy, ub in mm or rad, cx = 1 or 180/pi. In config units
    (mm, deg) that is u^5 + rate*u with rate = 1000*cy: {type: magri, rate: 1000*cy, c5: 1}."""
    c = parse({"type": "magri", "rate": 1000 * cy, "c5": 1}, "N*mm/deg" if rotational else "N/mm")
    cx = 180 / math.pi if rotational else 1.0
    for u_cfg in (-12.0, -3.0, -0.5, 0.0, 0.25, 2.0, 7.5, 12.0):
        ub = u_cfg / cx  # paper units: mm or rad
        eq90 = (ub * cx) ** 5 + 1000 * cx * ub * cy
        assert c(u_cfg) == pytest.approx(eq90, rel=1e-12, abs=1e-9)
    assert parse({"type": "magri", "rate": 1000})(2.0) == pytest.approx(2000 + 32), "c5 defaults to 1"


# ------------------------------------------------------------------------------------------------
# Tables
# ------------------------------------------------------------------------------------------------
PTS = [(-6.0, -9000.0), (-3.0, -3600.0), (0.0, 0.0), (3.0, 3600.0), (6.0, 9000.0)]  # macpherson top mount


def test_linear_table_interpolates_and_extrapolates_with_end_slopes():
    c = table_curve(PTS, "linear")
    for u, f in PTS:
        assert c(u) == pytest.approx(f)
    assert c(1.5) == pytest.approx(1800.0) and c(4.5) == pytest.approx(6300.0)
    # beyond the table, the end segments' slopes continue
    assert c(10.0) == pytest.approx(9000 + 4 * (9000 - 3600) / 3)
    assert c(-10.0) == pytest.approx(-9000 - 4 * (9000 - 3600) / 3)
    np.testing.assert_allclose(fd_slope(c, np.array([7.0, 50.0, -7.0, -50.0])), [1800.0] * 4, rtol=1e-6)


def test_smooth_table_is_c1_monotone_and_extrapolates_with_end_slopes():
    c = table_curve(PTS, "smooth")
    for u, f in PTS:
        assert c(u) == pytest.approx(f, abs=1e-9)
    # C1 at the interior knots: left and right slopes agree
    for u, _ in PTS[1:-1]:
        left = (c(u) - c(u - 1e-6)) / 1e-6
        right = (c(u + 1e-6) - c(u)) / 1e-6
        assert left == pytest.approx(right, rel=1e-4)
    # no overshoot between measured points, monotone
    fine = np.linspace(-6, 6, 1201)
    assert np.all(np.diff(c(fine)) >= -1e-9)
    # end slopes are the end secants and continue outside the table
    end = (9000 - 3600) / 3
    np.testing.assert_allclose(fd_slope(c, np.array([6.5, 30.0, -6.5, -30.0])), [end] * 4, rtol=1e-6)
    assert c(16.0) == pytest.approx(9000 + 10 * end)


@SETTINGS
@given(st.lists(st.tuples(st.floats(0.05, 20), st.one_of(st.just(0.0), st.floats(1e-3, 5000))), min_size=1, max_size=5),
       st.lists(st.tuples(st.floats(0.05, 20), st.one_of(st.just(0.0), st.floats(1e-3, 5000))), min_size=1, max_size=5))
def test_random_monotone_tables(neg, pos):
    """Any non-decreasing table through zero: both interpolations pass through the points and
    stay between neighbouring forces (no overshoot), the smooth one also at its segments' ends."""
    pts = [(0.0, 0.0)]
    for du, df in pos:
        pts.append((pts[-1][0] + du, pts[-1][1] + df))
    for du, df in neg:
        pts.insert(0, (pts[0][0] - du, pts[0][1] - df))
    for interp in ("linear", "smooth"):
        c = table_curve(pts, interp)
        for (u0, f0), (u1, f1) in zip(pts[:-1], pts[1:]):
            assert c(u0) == pytest.approx(f0, abs=1e-6 * max(1, abs(f0)))
            mid = np.linspace(u0, u1, 7)
            v = c(mid)
            tol = 1e-6 * max(1.0, abs(f0), abs(f1))
            assert np.all(v >= f0 - tol) and np.all(v <= f1 + tol), (interp, pts)
        assert c(0.0) == pytest.approx(0.0, abs=1e-6)


def test_parse_table_and_its_checks():
    c = parse({"type": "table", "interpolation": "smooth", "points": [list(p) for p in PTS]})
    assert c(3.0) == pytest.approx(3600.0)
    with pytest.raises(ConfigError, match="zero force at zero deflection"):
        parse({"type": "table", "points": [[-1, -5], [0, 1], [1, 7]]})
    with pytest.raises(ConfigError, match="strictly increasing deflections"):
        parse({"type": "table", "points": [[-1, -5], [1, 7], [0.5, 8]]})
    with pytest.raises(ConfigError, match="at least 3"):
        parse({"type": "table", "interpolation": "smooth", "points": [[-1, -5], [1, 5]]})


# ------------------------------------------------------------------------------------------------
# Clearance, stops, sums, scaling
# ------------------------------------------------------------------------------------------------
def test_clearance_dead_band():
    k, cl = 500.0, 2.0
    c = with_clearance(linear_curve(k), cl)
    want = np.where(U > cl, k * (U - cl), np.where(U < -cl, k * (U + cl), 0.0))
    np.testing.assert_allclose(c(U), want, atol=1e-9)
    assert c(1.999) == 0.0 and c(-1.999) == 0.0
    assert with_clearance(linear_curve(k), 0.0) == linear_curve(k)
    np.testing.assert_allclose(parse({"type": "linear", "rate": k, "clearance": cl})(U), want, atol=1e-9)


def test_clearance_on_a_table():
    t = table_curve(PTS, "smooth")
    c = with_clearance(t, 1.5)
    for u in (-9.0, -4.0, -1.6, 1.6, 4.0, 9.0):
        assert c(u) == pytest.approx(t(u - math.copysign(1.5, u)), abs=1e-9)
    assert c(np.array([-1.5, -1.0, 0.0, 1.0, 1.4])).tolist() == [0.0] * 5


def test_bump_stop_eq_95():
    """Eq. 95 bump stop: 0.2*((u - cl)^5 + 1000*(u - cl)) beyond cl = 40 mm, on a 60 N/mm spring."""
    stop = stop_curve(polynomial_curve([200, 0, 0, 0, 0.2]), 40.0, "bump")
    spring = add_curves(linear_curve(60.0), stop)
    for u in (-80.0, -10.0, 0.0, 39.9, 40.0):
        assert stop(u) == 0.0 and spring(u) == pytest.approx(60 * u)
    for u in (40.5, 45.0, 55.0):
        d = u - 40
        # add_curves re-expands (u - 40)^5 about u = 0: terms of 0.2 * 40^5 = 2e7 N cancel, so
        # about 1e-8 N of rounding is expected
        assert spring(u) == pytest.approx(60 * u + 0.2 * (d ** 5 + 1000 * d), rel=1e-10)


def test_rebound_stop():
    stop = stop_curve(linear_curve(2000.0), 80.0, "rebound")
    for u in (-79.9, -80.0, 0.0, 200.0):
        assert stop(u) == 0.0
    assert stop(-85.0) == pytest.approx(2000 * -5.0)
    assert stop(-100.0) == pytest.approx(2000 * -20.0)


def test_add_curves_is_pointwise_sum():
    parts = [linear_curve(28.0), stop_curve(polynomial_curve([150, 0, 0, 0, 0.05]), 55, "bump"),
             stop_curve(linear_curve(2000), 80, "rebound"), with_clearance(table_curve(PTS, "smooth"), 1.0),
             table_curve(PTS, "linear")]
    total = parts[0]
    for p in parts[1:]:
        total = add_curves(total, p)
    u = np.concatenate([np.linspace(-120, 120, 961), [k for p in parts for k in p.knots]])
    want = sum(p(u) for p in parts)
    np.testing.assert_allclose(total(u), want, rtol=1e-9, atol=1e-6)
    assert tuple(sorted(total.knots)) == total.knots


def test_scaled():
    base = polynomial_curve([1000.0, 3.0, 0.0, 0.0, 1.0])
    non = base.scaled(2.5, part="nonlinear")
    np.testing.assert_allclose(non(U), 1000 * U + 2.5 * (3 * U ** 2 + U ** 5), rtol=1e-12, atol=1e-9)
    assert non.slope_at_zero() == pytest.approx(base.slope_at_zero()), "the linear rate stays"
    np.testing.assert_allclose(base.scaled(0.5)(U), 0.5 * base(U), rtol=1e-12, atol=1e-9)
    # the paper's Section 6 K scales the fifth-degree term of an Eq. 90 curve
    m = parse({"type": "magri", "rate": 1500, "c5": 1}).scaled(0.4, "nonlinear")
    assert m(3.0) == pytest.approx(1500 * 3 + 0.4 * 3 ** 5)
    assert linear_curve(60).scaled(7.0, "nonlinear")(2.0) == 120.0, "a linear curve has no nonlinear part"
    with pytest.raises(ValueError):
        base.scaled(2.0, part="quadratic")
    t = table_curve(PTS, "linear").scaled(3.0)
    assert t(3.0) == pytest.approx(3 * 3600.0) and t(10.0) == pytest.approx(3 * table_curve(PTS)(10.0))


# ------------------------------------------------------------------------------------------------
# CurveBank: vectorised evaluation and complex-step slopes
# ------------------------------------------------------------------------------------------------
def _mixed_curves():
    return (linear_curve(1000.0), polynomial_curve([150, 0, 0, 0, 0.05]),
            parse({"type": "magri", "rate": 30000, "c5": 1}, "N*mm/deg"),
            table_curve(PTS, "linear"), table_curve(PTS, "smooth"), with_clearance(linear_curve(500), 2.0),
            add_curves(linear_curve(60), stop_curve(polynomial_curve([200, 0, 0, 0, 0.2]), 40, "bump")),
            stop_curve(linear_curve(2000), 80, "rebound"), with_clearance(table_curve(PTS, "smooth"), 1.5),
            Curve())


def test_curvebank_agrees_with_curve_call():
    curves = _mixed_curves()
    bank = CurveBank(curves)
    assert len(bank) == len(curves) and not bank.simple
    rng = np.random.default_rng(7)
    u = rng.uniform(-100, 100, size=(4, 50, len(curves)))
    u[0, 0, :] = 0.0
    u[0, 1, 3] = -3.0  # exactly on knots
    u[0, 1, 5] = 2.0
    out = bank.evaluate(u)
    assert out.shape == u.shape
    for j, c in enumerate(curves):
        np.testing.assert_allclose(out[..., j], c(u[..., j]), rtol=1e-12, atol=1e-9)


def test_simple_curvebank_agrees_with_curve_call():
    curves = (linear_curve(3000.0), polynomial_curve([1000, 0, 0, 0, 1]), polynomial_curve([2, -1, 0.5]))
    bank = CurveBank(curves)
    assert bank.simple
    u = np.random.default_rng(3).uniform(-20, 20, size=(30, 3))
    for j, c in enumerate(curves):
        np.testing.assert_allclose(bank.evaluate(u)[:, j], c(u[:, j]), rtol=1e-12, atol=1e-9)


@SETTINGS
@given(st.lists(st.floats(-110, 110), min_size=1, max_size=20))
def test_curvebank_property(values):
    curves = _mixed_curves()
    bank = CurveBank(curves)
    u = np.repeat(np.array(values)[:, None], len(curves), axis=1)
    out = bank.evaluate(u)
    for j, c in enumerate(curves):
        np.testing.assert_allclose(out[:, j], c(u[:, j]), rtol=1e-12, atol=1e-9)


def test_complex_step_slope_equals_finite_difference():
    curves = _mixed_curves()
    bank = CurveBank(curves)
    knots = sorted({k for c in curves for k in c.knots})
    u0 = np.array([v for v in np.linspace(-95, 95, 77) if min(abs(v - k) for k in knots) > 1e-3])
    u = np.repeat(u0[:, None], len(curves), axis=1)
    cs = cs_slope(bank, u)
    # the complex step keeps the real part: the same forces as the real evaluation
    np.testing.assert_allclose(bank.evaluate(u + 1e-30j).real, bank.evaluate(u), rtol=1e-14, atol=0)
    for j, c in enumerate(curves):
        fd = fd_slope(c, u0)
        scale = max(1.0, np.abs(fd).max())
        np.testing.assert_allclose(cs[:, j], fd, rtol=1e-6, atol=1e-6 * scale, err_msg=f"curve {j}")


def test_complex_step_picks_the_segment_of_the_real_part():
    """At a knot, the complex step gives the slope of the segment the real part selects (the
    right-hand one), never a mix: e.g. just inside a dead band the slope is exactly 0."""
    bank = CurveBank((with_clearance(linear_curve(500), 2.0), stop_curve(linear_curve(2000), 80, "rebound")))
    s = cs_slope(bank, np.array([[2.0, -80.0], [1.999, -80.001], [2.001, -79.999]]))
    np.testing.assert_array_equal(s, [[500.0, 0.0], [0.0, 2000.0], [500.0, 0.0]])
