"""The compiled kernel computes the same equations as the numpy reference."""
import numpy as np
import pytest

from virtual_kc import LoadCase, SolverOptions, load_model, solve
from virtual_kc.resources import bundled_names
from virtual_kc.model import equations as residual
from virtual_kc.solver import kernel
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


def _both_wheels(m, fy_N):
    from virtual_kc.solver.loads import wheel_load
    return LoadCase(loads=tuple(wheel_load(w, (0.0, fy_N, 4709.0)) for w in m.wheels))


@pytest.mark.parametrize("compiled", [True, False])
def test_the_watchdog_keeps_full_newton_steps_and_finds_the_same_equilibrium(compiled):
    """The axle from rest under -4 kN lateral on both wheels: the first full Newton step raises
    the merit, the next one cuts it far below the start (Newton's basin), so the watchdog keeps
    both where the line search alone creeps along (15 iterations). Same equilibrium either way,
    in equilibrium; compiled and numpy Newton take the same iterations."""
    m = load_model("double_wishbone_axle.yaml")
    lc = _both_wheels(m, -4000.0)
    wd = solve(m, lc, options=SolverOptions(compiled=compiled))
    ls = solve(m, lc, options=SolverOptions(compiled=compiled, watchdog=False))
    assert wd.converged and ls.converged
    assert wd.iterations <= 8 < 12 <= ls.iterations, (wd.iterations, ls.iterations)
    np.testing.assert_allclose(wd.x, ls.x, rtol=0, atol=1e-7)
    assert wd.equilibrium_error() < 1e-6
    other = solve(m, lc, options=SolverOptions(compiled=not compiled))
    assert other.iterations == wd.iterations
    np.testing.assert_allclose(other.x, wd.x, rtol=0, atol=1e-9)


def test_the_watchdog_does_not_take_a_lucky_dip():
    """The MacPherson corner at -4 kN lateral from rest: the strut wants to spin (pure Newton
    diverges), and a two-step dip in the merit that is not Newton-like convergence must not be
    taken (it stalled there and halved the load step). One load step, the same equilibrium as the
    line search alone."""
    m = load_model("macpherson.yaml")
    lc = _both_wheels(m, -4000.0)
    wd = solve(m, lc)
    ls = solve(m, lc, options=SolverOptions(watchdog=False))
    assert wd.converged and wd.substeps == 1 and wd.iterations <= ls.iterations
    np.testing.assert_allclose(wd.x, ls.x, rtol=0, atol=1e-7)


@pytest.mark.parametrize("name", bundled_names("config"))
def test_the_closed_form_columns_are_the_complex_step(name):
    """The translation and rotation columns are differentiated in closed form, the spring rods'
    by the complex step; each block equals the numpy complex step of the whole residual, at states
    turned by up to a few tenths of a radian, with and without wheel pads."""
    m = load_model(name)
    nE = m.layout.n_entities
    blocks = {"translation": [6 * e + i for e in range(nE) for i in range(3)],
              "rotation": [6 * e + 3 + i for e in range(nE) for i in range(3)],
              "spring rod": list(range(6 * nE, m.n_unknowns))}
    for seed, pad_mm, spread in ((3, None, 0.1), (4, 20.0, 0.3)):
        act = to_action(m, LoadCase.at_wheel(m, (800, -2500, 4000), (2e4, -1e4, 5e4), rack_mm=-4,
                                             wheel_travel_mm=pad_mm))
        U = np.random.default_rng(seed).normal(size=m.n_unknowns) * spread
        _, J_np = residual.jacobian(m, U, act)
        _, J_k = kernel.jacobian(m, U, act)
        for what, cols in blocks.items():
            if cols:
                scale = np.abs(J_np[:, cols]).max()
                err = np.abs(J_k[:, cols] - J_np[:, cols]).max() / scale
                assert err < 1e-11, (what, seed, err)
