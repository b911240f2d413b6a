"""The maps' load tables: how the outputs bend with the load (docs/fmu.md, "The load tables").

A node's slopes (:mod:`.maps`) hold the response to a wheel-centre load to first order. The
paper's double wishbone is soft enough that the bundled sequences' loads bend it far beyond that
(6 kN of braking at the contact patch: the linear term misses the wheel centre by 5.8 mm and toe
by 1.7 deg). So each wheel's load is also tabulated, one *load channel* at a time:

- A wheel's wrench at the wheel centre ``u`` (:data:`.maps.LOADS`: N and N*m) is written in the
  basis of the bundled sequences' load patterns (:data:`CHANNELS`), ``u = B a``: the longitudinal
  force at the contact patch with the moment it carries to the wheel centre (longitudinal_braking),
  the longitudinal force at the wheel centre alone (longitudinal_traction), the lateral and vertical
  forces at the contact patch (lateral; the wheel load), pure moments about X and Z (aligning_torque).
  ``B`` (one per wheel, from its design wheel centre and contact patch) is a basis whenever the
  contact patch is below the wheel centre, so every wrench has its coordinates ``a = B^-1 u``, and
  each bundled sequence loads one channel only.
- At each node of the load grid (the travels and the rack, as the maps' grid, possibly coarser),
  for each wheel and channel, the node is solved at the channel's load levels
  (``levels * amplitude``: :data:`DEFAULT_LEVELS` evenly spaced in [-1, 1], zero among them),
  warm-started outward from the unloaded node along the load; a level records the *remainder*:
  the wheel's outputs' increment over the unloaded node minus the node's slopes' part (the maps'
  first-order term, slopes @ load), and its derivative along the channel (the level solve's own
  tangent, the pads included, minus the node's slope).
- The FMU adds to the maps' values + slopes @ load, per channel, the cubic Hermite interpolation
  of the levels' remainders and derivatives at the channel coordinate (beyond the end levels the
  end level's tangent line), multilinear over the load grid's cell; a combined load adds the
  channels' remainders (superposition). The slopes' part comes from the maps' own (finer) grid,
  so that a load grid coarser than the maps' costs less accuracy than the increments would.
- Loads on several channels of a wheel at once interact (braking winds the upright up 10 deg in
  side view, and a lateral force then acts on another geometry). The *cross* tables hold that to
  first order in the other channels, also from the level solves' own tangents: at channel i's
  level, the change of the wheel's slope along every other channel j, so that a combined load adds
  ``sum_i sum_(j != i) dG_ij(a_i) a_j`` (exact for every term linear in one of two channels; the
  bilinear term, which both ``dG_ij`` and ``dG_ji`` hold, is taken once: half of the mixed
  derivative times the level is taken off each table). Cubic Hermite between the levels with the
  not-a-knot spline's derivatives through them (beyond the end levels the tangent line), linear
  over the load grid's cell. Held in single precision, and read by the FMU (and the reference
  here) as 16-bit codes times a power of two per node, wheel, channel and level (the effects at
  full amplitude in mm and deg: 1/65,000 of the largest): a step's cost is its reads.
- On an axle the wheels' loads interact (the anti-roll bar carries both): braking one wheel changes
  how the other answers its own braking. The *coupling* holds it, channel by channel, without a
  solve of its own (:func:`coupling_factor`): a wheel's response to the other wheel's load on the
  same channel is its slope ``G`` along that load times a scalar of the other wheel's load alone,
  ``psi`` (the coupling through one force, the bar's, is exactly of this form), so that
  ``y_w(a_w, a_o) = y_w(a_w, 0) + G(a_w) psi(a_o) - G(0) a_o`` on top of the slopes. ``G(a_w)`` is
  the level solves' own tangent along the other wheel's load, at the wheel's own levels, linear
  between them and over the load grid's cell (a correction: cubic changed the errors by a few
  percent and doubled a step's reads); ``psi`` is fitted at the other wheel's levels to the
  wheel's outputs and their tangent (least squares over the outputs), cubic Hermite between them,
  linear over the cell. Loads on different channels of the two wheels superpose.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .hermite import Derivatives, cubic_axes, spline_operator, terms

CHANNELS = ("Fx_cp_N", "Fx_hub_N", "Fy_cp_N", "Fz_cp_N", "Mx_Nm", "Mz_Nm")
AMPLITUDES = np.array([6000.0, 4000.0, 4000.0, 4709.0, 1280.0, 200.0])
"""The channels' table ranges +-amplitude (N, N*m), the bundled sequences' largest loads:
longitudinal_braking 6 kN, longitudinal_traction 4 kN, lateral 4 kN, the 4709 N static wheel
load, 1280 N*m (4 kN at the contact patch 320 mm below the wheel centre), aligning_torque 200 N*m."""
CHANNEL_TEXT = {
    "Fx_cp_N": "longitudinal force at the contact patch (braking negative), with its moment about the wheel centre",
    "Fx_hub_N": "longitudinal force at the wheel centre, no moment (traction through the drive shafts)",
    "Fy_cp_N": "lateral force at the contact patch, with its moment about the wheel centre",
    "Fz_cp_N": "vertical force at the contact patch, with its moment about the wheel centre",
    "Mx_Nm": "moment about X at the wheel centre", "Mz_Nm": "moment about Z (aligning torque)"}
DEFAULT_LEVELS = 5           # levels per channel: -A, -A/2, 0, A/2, A
DEFAULT_LOAD_TRAVEL_NODES = 7   # 20 mm cells: the remainders vary slowly with travel
DEFAULT_LOAD_RACK_NODES = 7     # 10 mm cells


def pattern_matrix(model, wheel) -> np.ndarray:
    """(6, 6) ``B``: column j is channel j's wrench at the wheel centre per unit of the channel
    (N or N*m), rows :data:`.maps.LOADS`. ``d`` = contact patch - wheel centre at design (m)."""
    d = (np.asarray(model.hardpoints[wheel.contact_patch], float)
         - np.asarray(model.hardpoints[wheel.centre], float)) / 1000.0
    e = np.eye(3)
    B = np.zeros((6, 6))
    for j, (f, at_cp) in enumerate(((e[0], True), (e[0], False), (e[1], True), (e[2], True))):
        B[:3, j] = f
        B[3:, j] = np.cross(d, f) if at_cp else 0.0
    B[3, 4] = 1.0
    B[5, 5] = 1.0
    return B


def check_basis(model, patterns) -> None:
    for w, B in zip(model.wheels, patterns):
        if np.linalg.cond(B) > 1e8:
            raise ValueError(f"{model.file}: wheel {w.name}: the load channels are no basis of the wheel-centre "
                             "wrench (the contact patch is not below the wheel centre); expected a contact patch "
                             "below the wheel centre, or --load-levels 0 (the linear slopes only)")


def level_fractions(n: int) -> np.ndarray:
    return np.linspace(-1.0, 1.0, int(n))


def check_levels(n, source: str = "command line") -> None:
    if int(n) != n or (int(n) != 0 and (int(n) < 3 or int(n) % 2 == 0)):
        raise ValueError(f"{source}: --load-levels: found {n}; expected 0 (no load tables) or an odd whole "
                         "number >= 3 (zero load is a level)")


@dataclass(frozen=True)
class LoadTables:
    """``axes``: the load grid (the maps' axes' names, its own node values). ``fractions``: (K,)
    the levels as fractions of :data:`AMPLITUDES`. ``patterns``: (W, 6, 6) every wheel's ``B``.
    ``table``: (load nodes, W, outputs per wheel, 6 channels, 2, K): [..., 0, k] the wheel's outputs'
    remainder at level k (the increment over the unloaded node minus the node's slopes' part),
    [..., 1, k] its derivative along the channel (per N or N*m).
    ``coupling`` (axles, else None): (load nodes, W, W - 1, outputs per wheel, 6, K): for wheel w
    and every other wheel o (model order, w left out), the change of w's outputs' slope along o's
    channel (per N or N*m) at w's own level k over the unloaded node's. ``psi``: (load nodes, W,
    W - 1, 6, 2, K): [..., 0, k] the coupling factor of o's channel at o's level k on w's outputs
    (:func:`coupling_factor`, N or N*m), [..., 1, k] its derivative along o's channel.
    ``cross`` (None: maps of format /2): (load nodes, W, outputs per wheel, 6, 6, K): at channel
    i's level k, the change of the wheel's slope along channel j over the unloaded node's less
    half the mixed derivative times the level ([..., i, i, :] zero), each a single-precision
    number (:func:`single`)."""

    axes: tuple
    fractions: np.ndarray
    patterns: np.ndarray
    table: np.ndarray
    amplitudes: np.ndarray = field(default_factory=AMPLITUDES.copy)
    coupling: np.ndarray | None = None
    psi: np.ndarray | None = None
    cross: np.ndarray | None = None

    @property
    def shape(self) -> tuple:
        return tuple(a.size for a in self.axes)

    @cached_property
    def cross_derivatives(self) -> np.ndarray:
        """The cross tables' derivatives along channel i's levels (the not-a-knot spline's, in a
        fixed order of operations so that the FMU's header holds the same numbers), single."""
        lev = self.levels()
        d = np.zeros_like(self.cross)
        for i in range(6):
            S = spline_operator(lev[i])
            for k in range(S.shape[0]):
                acc = 0.0
                for m in range(S.shape[1]):
                    acc = acc + S[k, m] * self.cross[..., i, :, m]
                d[..., i, :, k] = acc
        return single(d)

    @cached_property
    def cross_codes(self) -> tuple:
        """The cross tables as the FMU holds them: ``(codes, scales)``, codes (load nodes, W,
        outputs per wheel, 6 (i), 6 (j), K, 2) whole numbers in +-CROSS_CODE_MAX, scales (load
        nodes, W, 6, K) powers of two, so that ``codes * scale`` is, per output, channels i, j
        and level k, ``[X_ij A_j w_o, X_ij' A_j A_i w_o]``: the table and its derivative along i
        in the output's unit (``w_o``: :data:`OUTPUT_WEIGHTS`) at full amplitudes of j (and of i),
        one scale per node, wheel, channel i and level (the outputs' magnitudes are alike so)."""
        A = self.amplitudes
        w = OUTPUT_WEIGHTS[:self.cross.shape[2]][None, None, :, None, None, None]
        t = np.stack([self.cross * A[None, None, None, None, :, None] * w,
                      self.cross_derivatives * A[None, None, None, None, :, None] * A[None, None, None, :, None, None] * w],
                     axis=-1)
        big = np.abs(t).max(axis=(2, 4, 6))  # (n, W, 6, K)
        scales = np.where(big > 0, 2.0 ** np.ceil(np.log2(np.where(big > 0, big, 1.0) / CROSS_CODE_MAX)), 1.0)
        codes = np.rint(t / scales[:, :, None, :, None, :, None])
        return codes, scales

    @cached_property
    def cross_decoded(self) -> np.ndarray:
        """``codes * scale`` of :attr:`cross_codes`: what the FMU's step reads."""
        codes, scales = self.cross_codes
        return codes * scales[:, :, None, :, None, :, None]

    def levels(self) -> np.ndarray:
        """(6, K) the levels of every channel, N or N*m."""
        return self.amplitudes[:, None] * self.fractions[None, :]

    def coordinates(self, load) -> np.ndarray:
        """(W, 6) every wheel's channel coordinates ``B^-1 u`` of ``load`` (W * 6, LOADS units)."""
        u = np.asarray(load, float).reshape(len(self.patterns), 6)
        return np.array([inverse(B) @ uk for B, uk in zip(self.patterns, u)])

    @cached_property
    def derivatives(self) -> Derivatives:
        """The table and its spline derivatives along the load grid's axes (:mod:`.hermite`), by mask."""
        return Derivatives(self.axes, self.table)

    def remainders(self, point, load, cubic: bool = True, slopes=None) -> np.ndarray:
        """(W, outputs per wheel) every wheel's outputs' remainder under ``load``: the Hermite
        interpolation of each channel's levels, interpolated over the load grid's cell (:mod:`.hermite`:
        cubic along the wheel's own travel, linear along the other axes; ``cubic=False``:
        multilinear), summed over the channels; with the cross tables plus ``dG_ij(a_i) a_j`` for
        every two channels (``dG`` cubic Hermite between the levels, multilinear over the cell); with
        the coupling (axles) plus, per other wheel and
        channel, ``(G0 + dG(a_w)) psi(a_o) - G0 a_o``, ``G0`` from ``slopes`` (W outputs, 6 W: the
        maps' slopes at ``point``, LOADS units) and the patterns, ``dG`` linear between the levels
        (held beyond the end levels), ``psi`` cubic Hermite, both multilinear over the cell."""
        nw = len(self.patterns)
        a = self.coordinates(load)
        lev = self.levels()
        out = np.zeros((nw, self.table.shape[2]))
        for k in range(nw):
            acc = 0.0
            cub = cubic_axes(nw, len(self.axes), k, False) if cubic else ()
            for n, mask, w in terms(self.axes, point, cub):
                acc = acc + w * self.derivatives[mask][n, k]
            for i in range(6):
                out[k] += hermite(lev[i], acc[:, i, 0, :], acc[:, i, 1, :], a[k, i])
        cell = terms(self.axes, point, ())
        if self.cross is not None:
            dec = self.cross_decoded
            unit = 1.0 / OUTPUT_WEIGHTS[:self.table.shape[2]]
            for k in range(nw):
                x = sum(w * dec[n, k] for n, _, w in cell)   # (outputs, i, j, K, 2)
                for i in range(6):
                    g = hermite(lev[i], x[:, i, :, :, 0], x[:, i, :, :, 1] / self.amplitudes[i], a[k, i])
                    out[k] += (g @ (a[k] / self.amplitudes)) * unit
        if self.coupling is None or nw < 2:
            return out
        if slopes is None:
            raise ValueError("the coupling needs the maps' slopes at the point")
        no = self.table.shape[2]
        for k in range(nw):
            cacc = sum(w * self.coupling[n, k] for n, _, w in cell)
            pacc = sum(w * self.psi[n, k] for n, _, w in cell)
            for p, o in enumerate(others(nw, k)):
                G0 = np.asarray(slopes, float)[k * no:(k + 1) * no, 6 * o:6 * o + 6] @ self.patterns[o]
                for i in range(6):
                    dG = linear(lev[i], cacc[p, :, i, :], a[k, i])
                    psi = hermite(lev[i], pacc[p, i, 0, :], pacc[p, i, 1, :], a[o, i])
                    out[k] += (G0[:, i] + dG) * psi - G0[:, i] * a[o, i]
        return out


def others(n_wheels: int, wheel: int) -> list:
    """The other wheels of ``wheel``, model order: the coupling tables' third axis."""
    return [o for o in range(n_wheels) if o != wheel]


CROSS_CODE_MAX = 32767.0
"""The cross tables' codes are 16-bit whole numbers (:attr:`LoadTables.cross_codes`)."""
OUTPUT_WEIGHTS = np.array([1.0] * 3 + [360.0 / np.pi] * 4 + [1.0] * 8)
"""Per output (:data:`.maps.OUTPUTS`) its weight in the coupling factor's fit: mm and deg as they
are, the quaternion's components in about deg (a rotation of t rad moves them t/2)."""


def coupling_factor(change, slope) -> float:
    """``psi``: the scalar that best takes a wheel's slope along another wheel's channel
    (``slope``, per output) to its outputs' ``change`` (least squares over the outputs, weighted
    by :data:`OUTPUT_WEIGHTS`). Exact when the wheels are coupled through one force (an anti-roll
    bar): the change is then the slope times that force's change per its rate. NaN when the
    slope is zero (no coupling: the caller keeps the load itself)."""
    g = OUTPUT_WEIGHTS * np.asarray(slope, float)
    den = float(g @ g)
    if not den > 1e-24:
        return float("nan")
    return float(g @ (OUTPUT_WEIGHTS * np.asarray(change, float))) / den


def single(values) -> np.ndarray:
    """``values`` rounded to single precision (the FMU's floats), as doubles."""
    return np.asarray(values, dtype=np.float64).astype(np.float32).astype(np.float64)


def linear(levels, values, x) -> np.ndarray:
    """Piecewise-linear interpolation at ``x`` of ``values`` (..., K) at the increasing ``levels``,
    held beyond the end levels. The arithmetic of kc_fmu.c's coupling."""
    K = len(levels)
    if x <= levels[0]:
        return values[..., 0]
    if x >= levels[K - 1]:
        return values[..., K - 1]
    j = 0
    while j < K - 2 and x >= levels[j + 1]:
        j += 1
    s = (x - levels[j]) / (levels[j + 1] - levels[j])
    return (1.0 - s) * values[..., j] + s * values[..., j + 1]


def inverse(B) -> np.ndarray:
    """``B^-1`` (the FMU's data header holds this same matrix)."""
    return np.linalg.inv(np.asarray(B, float))


def hermite(levels, values, slopes, x) -> np.ndarray:
    """Piecewise cubic Hermite interpolation at ``x`` of ``values`` (..., K) with derivatives
    ``slopes`` (..., K) at the increasing ``levels`` (K); beyond the end levels the end level's
    tangent line. The arithmetic of kc_fmu.c's ``kc_hermite``."""
    K = len(levels)
    if x <= levels[0]:
        return values[..., 0] + slopes[..., 0] * (x - levels[0])
    if x >= levels[K - 1]:
        return values[..., K - 1] + slopes[..., K - 1] * (x - levels[K - 1])
    j = 0
    while j < K - 2 and x >= levels[j + 1]:
        j += 1
    h = levels[j + 1] - levels[j]
    s = (x - levels[j]) / h
    s2 = s * s
    s3 = s2 * s
    return ((2.0 * s3 - 3.0 * s2 + 1.0) * values[..., j] + (s3 - 2.0 * s2 + s) * h * slopes[..., j]
            + (-2.0 * s3 + 3.0 * s2) * values[..., j + 1] + (s3 - s2) * h * slopes[..., j + 1])


def cross_column_names(prefixes, outputs, n_levels: int) -> list:
    """``load_cross.csv``'s columns after ``node`` and the axes: per wheel, output (``outputs``:
    those the others follow from), channel i, other channel j ``<p>xG_<output>_<i>_per_<j>_L<k>``
    for every level k of channel i (per N or N*m of j)."""
    return [f"{p}xG_{out}_{ci}_per_{cj}_L{k}" for p in prefixes for out in outputs for ci in CHANNELS
            for cj in CHANNELS if cj != ci for k in range(int(n_levels))]


def coupling_column_names(prefixes, outputs, n_levels: int) -> list:
    """``load_coupling.csv``'s columns after ``node`` and the axes, in the order of
    :attr:`LoadTables.coupling` raveled then :attr:`LoadTables.psi` raveled: per wheel, other
    wheel, output, channel ``<p>cG_<output>_per_<o>.<channel>_L<k>`` (the change of the slope along
    the other wheel's channel at the wheel's own level k) for every k; then per wheel, other
    wheel, channel ``<p>psi_<o>.<channel>_L<k>`` and ``<p>dpsi_<o>.<channel>_L<k>``."""
    K = range(int(n_levels))
    cols = []
    for k, p in enumerate(prefixes):
        for o in others(len(prefixes), k):
            q = prefixes[o]
            for out in outputs:
                for c in CHANNELS:
                    cols += [f"{p}cG_{out}_per_{q}{c}_L{j}" for j in K]
    for k, p in enumerate(prefixes):
        for o in others(len(prefixes), k):
            q = prefixes[o]
            for c in CHANNELS:
                cols += [f"{p}psi_{q}{c}_L{j}" for j in K]
                cols += [f"{p}dpsi_{q}{c}_L{j}" for j in K]
    return cols


def column_names(prefixes, outputs, n_levels: int) -> list:
    """``load_tables.csv``'s columns after ``node`` and the axes, in the order of
    :attr:`LoadTables.table` raveled: per wheel, output, channel, ``<p>rem_<output>_<channel>_L<k>``
    (the remainder at level k) for every level k, then ``<p>d_<output>_per_<channel>_L<k>``."""
    cols = []
    for p in prefixes:
        for o in outputs:
            for c in CHANNELS:
                cols += [f"{p}rem_{o}_{c}_L{k}" for k in range(int(n_levels))]
                cols += [f"{p}d_{o}_per_{c}_L{k}" for k in range(int(n_levels))]
    return cols
