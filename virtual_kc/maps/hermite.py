"""Cubic interpolation along the maps' travel and rack axes (docs/fmu.md, "What a step computes").

Multilinear interpolation leaves an error of the second order in the cell size; under the
bundled sequences' loads it is what misses the targets (the loaded response bends along the
travels: braking toe 0.025 deg at the default grid's rebound / full-rack corner). So every table
(the node values, the slopes, the load tables' remainders) is interpolated along each wheel's own
travel axis and the rack axis by **cubic Hermite** interpolation, tensor product, with the
node derivatives of the **not-a-knot cubic spline** through the nodes of each axis line: the
tensor-product cubic spline, C2 along those axes, exact for any function cubic in each of them.
Along another wheel's travel (an axle's opposite wheel: the anti-roll bar's weak coupling) the
interpolation stays linear.

The derivatives are a linear function of the tables (:func:`spline_operator`: ``f' = S f`` along an
axis), so the maps' files hold no more than before: a reader (the FMU at instantiation,
:class:`Maps` here) computes them. Why the spline and not each node solve's own tangent
(the implicit function theorem gives ``d outputs / d travel`` exactly): the slopes' and the load
remainders' derivatives along the travels would be second derivatives of the solve, which the
solver's tangent does not give, and the spline's are as accurate (fourth order in the cell) for
every table alike, at no extra solve.
"""
from __future__ import annotations

import numpy as np


def spline_operator(x) -> np.ndarray:
    """(n, n) ``S``: the node derivatives ``S @ f`` of the not-a-knot cubic spline through ``f`` at
    the increasing nodes ``x`` (n >= 4); n = 3: the parabola's, n = 2: the chord's."""
    x = np.asarray(x, float)
    n = len(x)
    h = np.diff(x)
    if n == 2:
        return np.array([[-1.0, 1.0], [-1.0, 1.0]]) / h[0]
    if n == 3:  # the parabola through the three nodes
        S = np.zeros((3, 3))
        for i in range(3):
            for j in range(3):
                others = [k for k in range(3) if k != j]
                den = np.prod([x[j] - x[k] for k in others])
                S[i, j] = sum(np.prod([x[i] - x[k] for k in others if k != m]) for m in others) / den
        return S
    # unknown slopes m, with delta_i = (f_{i+1} - f_i) / h_i = (E f)_i:  A m = R f
    E = np.zeros((n - 1, n))
    for i in range(n - 1):
        E[i, i], E[i, i + 1] = -1.0 / h[i], 1.0 / h[i]
    A = np.zeros((n, n))
    R = np.zeros((n, n))
    for i in range(1, n - 1):  # the second derivative continuous at the interior nodes
        A[i, i - 1], A[i, i], A[i, i + 1] = h[i], 2.0 * (h[i - 1] + h[i]), h[i - 1]
        R[i] = 3.0 * (h[i] * E[i - 1] + h[i - 1] * E[i])
    # not-a-knot: the third derivative continuous at the second and the last but one node;
    # on a cell, f''' = 6 (m_i + m_{i+1} - 2 delta_i) / h_i^2
    for row, (a, b) in ((0, (0, 1)), (n - 1, (n - 3, n - 2))):
        A[row, a] += 1.0 / h[a] ** 2
        A[row, a + 1] += 1.0 / h[a] ** 2 - 1.0 / h[b] ** 2
        A[row, b + 1] -= 1.0 / h[b] ** 2
        R[row] = 2.0 * (E[a] / h[a] ** 2 - E[b] / h[b] ** 2)
    return np.linalg.solve(A, R)


def derivative(table, axis_sizes, axis: int, S) -> np.ndarray:
    """``table`` (nodes in C order over ``axis_sizes``, ...) differentiated along grid axis
    ``axis`` by the spline operator ``S`` of that axis."""
    t = np.asarray(table, float)
    g = t.reshape(tuple(axis_sizes) + t.shape[1:])
    d = np.moveaxis(np.tensordot(S, np.moveaxis(g, axis, 0), axes=(1, 0)), 0, axis)
    return d.reshape(t.shape)


def cubic_axes(n_wheels: int, n_axes: int, wheel: int, rack: bool = True) -> tuple:
    """The axes along which a table of wheel ``wheel``'s outputs is cubic: its own travel, and
    with ``rack`` the rack (the node values; the slopes and the load remainders: ``rack=False``)."""
    return (wheel,) + ((n_axes - 1,) if rack and n_axes > n_wheels else ())


def terms(axes, point, cubic) -> list:
    """``[(node, mask, weight)]`` of the interpolation at ``point`` (each axis clamped to its end
    nodes) in the cell holding it: ``sum weight * d^mask table[node]``, ``mask`` a bit per axis
    (bit a: the derivative along axis a; only the axes in ``cubic``, which get the cubic Hermite
    basis, the others the linear one). Terms of weight zero are left out. The order of kc_fmu.c."""
    shape = tuple(a.size for a in axes)
    per_axis = []
    for k, (a, x) in enumerate(zip(axes, point)):
        v = a.values
        x = min(max(float(x), v[0]), v[-1])
        i = max(min(int(np.searchsorted(v, x, side="right")) - 1, len(v) - 2), 0)
        h = v[i + 1] - v[i]
        s = (x - v[i]) / h
        if k in cubic:
            s2, s3 = s * s, s * s * s
            per_axis.append([(i, 0, 2.0 * s3 - 3.0 * s2 + 1.0), (i + 1, 0, -2.0 * s3 + 3.0 * s2),
                             (i, 1, (s3 - 2.0 * s2 + s) * h), (i + 1, 1, (s3 - s2) * h)])
        else:
            per_axis.append([(i, 0, 1.0 - s), (i + 1, 0, s)])
    out = [((), 0, 1.0)]
    for k, opts in enumerate(per_axis):
        out = [(idx + (j,), mask | (d << k), w * wk) for idx, mask, w in out for j, d, wk in opts]
    return [(int(np.ravel_multi_index(idx, shape)), mask, w) for idx, mask, w in out if w != 0.0]


class Derivatives:
    """The derivative tables of ``table`` (nodes, ...) on ``axes``, by mask (a bit per axis),
    computed on first use."""

    def __init__(self, axes, table):
        self.sizes = tuple(a.size for a in axes)
        self.ops = [spline_operator(a.values) for a in axes]
        self.cache = {0: np.asarray(table, float)}

    def __getitem__(self, mask: int) -> np.ndarray:
        if mask not in self.cache:
            a = mask.bit_length() - 1  # the highest axis last: d(mask) = d_a d(mask without a)
            self.cache[mask] = derivative(self[mask & ~(1 << a)], self.sizes, a, self.ops[a])
        return self.cache[mask]
