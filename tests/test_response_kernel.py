"""The compiled wheel responses (virtual_kc/solver/response_kernel.py: the wheel-centre
compliance and every wheel's bump response from one LU of the exact tangent) agree with the
numpy reference, and the compliance and geometry metrics of a step use them."""
import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.analysis import metrics
from virtual_kc.analysis.compliance import in_wheel_axes, wheel_compliance_matrix, wheel_compliance_numpy
from virtual_kc.resources import bundled_names
from virtual_kc.solver import response_kernel
from virtual_kc.solver.loads import wheel_load

pytestmark = pytest.mark.skipif(not response_kernel.AVAILABLE, reason="numba is not installed")


def _results(m):
    """The static wheel load, a loaded state (forces and moments on every wheel, rack travel,
    wheel pads holding 5 mm) and braking at the wheel centres."""
    out = [solve(m, LoadCase(loads=tuple(wheel_load(w, (0, 0, 4709)) for w in m.wheels))),
           solve(m, LoadCase(loads=tuple(wheel_load(w, (1000, -3000 * w.side_sign, 5000), (1e4, 2e4, 3e4))
                                         for w in m.wheels), rack_mm=3.0, wheel_travel_mm=5.0)),
           solve(m, LoadCase(loads=tuple(wheel_load(w, (-2500, 0, 4709), at="centre") for w in m.wheels),
                             rack_mm=-2.0))]
    assert all(r.converged for r in out)
    return out


@pytest.mark.parametrize("name", bundled_names("config"))
def test_compiled_wheel_responses_match_the_numpy_reference(name):
    m = load_model(name)
    for r in _results(m):
        C, bump = r.wheel_responses
        ref = wheel_compliance_numpy(r, tangent=r.exact_tangent)  # the tangent the kernel solved (pad and all)
        assert C.shape == ref.shape == (6 * len(m.wheels),) * 2
        # rounding of two LU solves of the same system (7 right-hand sides against 6 and 1),
        # amplified by the tangent's condition (up to 2e9 on an axle): measured at most 4e-11 of
        # the largest entry of each block row (translations in mm/N, rotations in deg/N), none
        # on most single corners
        for rows in (slice(0, None, 6), slice(1, None, 6), slice(2, None, 6),
                     slice(3, None, 6), slice(4, None, 6), slice(5, None, 6)):
            scale = float(np.abs(ref[rows]).max())
            np.testing.assert_allclose(C[rows], ref[rows], rtol=0, atol=1e-9 * scale, err_msg=name)
        # what a step reports: the compiled matrix (under a wheel pad, the suspension's own:
        # tests/test_compliance_pad.py), its rotation rows in the wheel frame of a wheel that
        # declares its spin axis (unchanged without one)
        if r.action.act_entity is None or not len(r.action.act_entity):
            np.testing.assert_array_equal(wheel_compliance_matrix(r), in_wheel_axes(m, r.x, None, C.copy()))
        else:
            own = wheel_compliance_matrix(r)
            ref_own = in_wheel_axes(m, r.x, None, wheel_compliance_numpy(r))
            np.testing.assert_allclose(own, ref_own, rtol=0, atol=1e-9 * np.abs(own).max())
        J = r.exact_tangent
        for k, w in enumerate(m.wheels):
            e = m.layout.entity_index[w.carrier]
            R = r.body_pose(w.carrier)[1]
            df = np.zeros(m.n_unknowns)
            df[6 * e + 2] = 1.0
            df[6 * e + 3:6 * e + 6] = np.cross(R @ (m.hardpoints[w.contact_patch] - m.layout.ref_mm[e]), [0, 0, 1])
            want = -np.linalg.solve(J, df)
            np.testing.assert_allclose(bump[:, k], want, rtol=0, atol=1e-9 * np.abs(want).max(), err_msg=(name, w.name))
            assert np.abs(J @ bump[:, k] + df).max() <= 1e-9 * np.abs(df).max()  # it solves J dU = -df


@pytest.mark.parametrize("name", ["double_wishbone.yaml", "macpherson_axle.yaml", "pushrod_double_wishbone_axle.yaml"])
def test_geometry_metrics_from_the_shared_solve_match_their_own_solves(name):
    """The geometry channels of a step (SolveResult.geometry, from the compiled bump response)
    agree with the metrics computed with their own numpy solve to rounding."""
    m = load_model(name)
    for r in _results(m):
        got = r.geometry
        for w in m.wheels:
            p = m.channel_prefix(w)
            tw = metrics.carrier_twists(m, r.x, r.action, r.exact_tangent, wheel=w)  # its own solve
            ref = metrics.state_metrics(r, r.exact_tangent, wheel=w, side_sign=w.side_sign, twists=tw)
            assert ref
            for k, v in ref.items():
                assert got[p + k] == pytest.approx(v, rel=1e-9, abs=1e-9), (name, w.name, k)


def test_a_singular_tangent_raises_linalg_error():
    m = load_model("double_wishbone.yaml")
    r = _results(m)[0]
    with pytest.raises(np.linalg.LinAlgError):
        response_kernel.wheel_responses(m, r.x, np.zeros_like(r.exact_tangent))
