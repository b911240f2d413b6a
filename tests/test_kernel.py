"""The compiled kernel computes the same equations as the numpy reference."""
import numpy as np
import pytest

from virtual_kc import LoadCase, SolverOptions, load_model, solve
from virtual_kc.resources import bundled_names
from virtual_kc.solver import kernel, residual
from virtual_kc.solver.loads import to_action

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")


@pytest.mark.parametrize("name", bundled_names("config"))
def test_kernel_matches_numpy_residual_and_jacobian(name):
    m = load_model(name)
    act = to_action(m, LoadCase.at_wheel(m, (1000, -3000, 5000), (1e4, 2e4, 3e4), rack_mm=3, wheel_travel_mm=5.0))
    U = np.random.default_rng(1).normal(size=m.n_unknowns) * 0.05
    f_np, J_np = residual.jacobian(m, U, act)
    f_k, J_k = kernel.jacobian(m, U, act)
    np.testing.assert_allclose(kernel.residual(m, U, act), f_np, rtol=0, atol=1e-9 * np.abs(f_np).max())
    np.testing.assert_allclose(f_k, f_np, rtol=0, atol=1e-9 * np.abs(f_np).max())
    np.testing.assert_allclose(J_k, J_np, rtol=0, atol=1e-12 * np.abs(J_np).max())


def test_compiled_and_numpy_solves_agree():
    m = load_model("double_wishbone_nonlinear.yaml")
    lc = LoadCase.at_wheel(m, (-4080.96, -4630, 8009), (0, 0, 92.6e3), rack_mm=-20)
    a = solve(m, lc, options=SolverOptions(compiled=True))
    b = solve(m, lc, options=SolverOptions(compiled=False))
    assert a.converged and b.converged
    np.testing.assert_allclose(a.x, b.x, atol=1e-8)


def test_warm_start_reuses_the_tangent_and_matches_a_cold_solve():
    m = load_model("double_wishbone.yaml")
    prev = solve(m, LoadCase.at_wheel(m, (0, 0, 4709)))
    warm = solve(m, LoadCase.at_wheel(m, (0, -200, 4709)), start=prev)
    cold = solve(m, LoadCase.at_wheel(m, (0, -200, 4709)))
    assert warm.converged and warm.tangent is not None
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-7)
