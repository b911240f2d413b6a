"""K&C maps: the model tabulated on a grid of wheel travels and rack travel (issue 31, part 2).

The grid's axes are the wheel travel of every wheel of the model (an axle: each wheel's own axis,
so the opposite wheel's travel is an axis too; a single corner is an axle of one wheel) and the
rack travel when the model has a rack. At each node the model is solved the way the bounce
sequence drives travel: displacement control, a stiff wheel pad under every wheel holding its
contact patch at the node's vertical travel (:class:`~virtual_kc.solver.LoadCase`
``wheel_travel_mm``), ``rack_mm`` the node's rack travel, warm-started from the neighbouring node
as a sweep is. A node records

- every wheel's pose: the deformed wheel centre (mm, vehicle frame) and the wheel frame's
  orientation as a unit quaternion (x, y, z, w; w >= 0), and its wheel channels (the rig's names
  and signs, :mod:`virtual_kc.solver.result`) and pad force;
- the suspension's own wheel-centre compliance (:func:`virtual_kc.analysis.compliance.wheel_compliance_matrix`,
  the pad as the load it carries, as the design matrix reports it): ``(6 W, 6 W)``;
- the *travel-held* compliance: the same wrench's response with the pads holding the travels
  (the node solve's own tangent, the pads' stiffness included), which is what a solve at the
  node's travels plus a wheel-centre wrench answers to first order. Its rows are written as the
  outputs' derivatives (``d output / d load``), so that a map reader (the FMU) adds
  ``D @ load`` to the node's values: forces enter linearly about each node;
- and, on a load grid of its own, the load tables (:mod:`.load_tables`): every wheel's load, one
  bundled sequence's load pattern at a time, solved at a few levels in +-its amplitude, for what
  the load moves beyond the linear term.

:func:`tabulate` returns a :class:`Maps`; :func:`write_maps` writes it as CSV tables plus
``grid.json`` (docs/fmu.md describes every column); :func:`read_maps` reads them back.
"""
from __future__ import annotations

import csv
import hashlib
import json
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..analysis.compliance import COLS, ROWS, in_wheel_axes, wheel_compliance_matrix, wheel_compliance_numpy
from ..errors import ConfigError
from ..model.equations import jacobian as numpy_jacobian
from ..model.quaternions import quat_from_matrix
from ..model.rotations import matrix_from_angles
from ..solver import LoadCase, PointLoad, SolverOptions, solve
from ..solver import kernel
from .hermite import Derivatives, cubic_axes, terms
from .load_tables import CHANNELS as LOAD_CHANNELS
from .load_tables import (CHANNEL_TEXT, DEFAULT_LEVELS, DEFAULT_LOAD_RACK_NODES, DEFAULT_LOAD_TRAVEL_NODES, LoadTables,
                          check_basis, check_levels, level_fractions, pattern_matrix)
from .load_tables import column_names as load_table_columns
from .load_tables import coupling_column_names, cross_column_names, single

FORMAT = "virtual_kc.kc_maps/3"
FORMATS_READ = ("virtual_kc.kc_maps/1", "virtual_kc.kc_maps/2", FORMAT)  # /1: no load tables; /2: no coupling
TRAVEL_AXIS = "wheel_travel_mm"
RACK_AXIS = "rack_mm"
DEFAULT_TRAVEL_MM = (-60.0, 60.0)   # the bounce sequence's range
DEFAULT_TRAVEL_NODES = 13           # 10 mm cells
DEFAULT_RACK_MM = (-30.0, 30.0)     # the steer sequence's range
DEFAULT_RACK_NODES = 13             # 5 mm cells
MAX_NODES = 200_000
INTERPOLATION = ("tensor-product cubic Hermite with the node derivatives of the not-a-knot cubic spline along each "
                 "axis line (virtual_kc/maps/hermite.py): a wheel's values along its own travel and the rack, its "
                 "slopes and load remainders along its own travel; linear along the other axes")

POSE = ("centre_x_mm", "centre_y_mm", "centre_z_mm", "q_x", "q_y", "q_z", "q_w")
CHANNELS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg", "dTrack_mm", "dWheelbase_mm")
OUTPUTS = POSE + CHANNELS  # per wheel, in this order: what the FMU outputs
STORED_OUTPUTS = POSE + ("dCamber_deg", "dSWA_deg", "dToe_deg")
"""The outputs the others follow from: the FMU interpolates these, the cross tables hold these."""
DERIVED_OUTPUTS = {"dX_mm": ("centre_x_mm", False), "dY_mm": ("centre_y_mm", False), "dZ_mm": ("centre_z_mm", False),
                   "dTrack_mm": ("centre_y_mm", True), "dWheelbase_mm": ("centre_x_mm", False)}
"""The others: each the centre coordinate's displacement from design (True: times the wheel's side
sign, +1 left, -1 right), so that their changes are that coordinate's."""
LOADS = ("Fx_wc_N", "Fy_wc_N", "Fz_wc_N", "Mx_wc_Nm", "My_wc_Nm", "Mz_wc_Nm")  # per wheel: the FMU's load inputs
LOAD_SCALE = np.array([1.0, 1.0, 1.0, 1000.0, 1000.0, 1000.0])  # LOADS -> the compliance's (N, N*mm)
_QUAT_H = 1e-6  # rad: the central difference of the quaternion per carrier angle


@dataclass(frozen=True)
class Axis:
    name: str            # "wheel_travel_mm" (single corner), "<wheel>.wheel_travel_mm", "rack_mm"
    values: np.ndarray   # increasing node values, mm

    @property
    def size(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class Maps:
    """The tabulated model. ``axes``: the grid (node order: C order, the last axis fastest).
    ``values``: (nodes, W * len(OUTPUTS)) per wheel the outputs at the node, no load.
    ``slopes``: (nodes, W * len(OUTPUTS), W * 6) d output / d load (LOADS units: N and N*m) with the
    travels held. ``compliance``: (nodes, 6 W, 6 W) the suspension's own wheel-centre compliance
    (:data:`ROWS` per :data:`COLS`, mm, deg, N, N*mm). ``pad_force_N``: (nodes, W)."""

    model_name: str
    model_file: str
    wheels: tuple        # wheel names, model order
    prefixes: tuple      # channel prefixes ("" on a single corner, "<wheel>." on an axle)
    sides: tuple
    axes: tuple
    values: np.ndarray
    slopes: np.ndarray
    compliance: np.ndarray
    pad_force_N: np.ndarray
    digest: str = ""
    tabulate_s: float = 0.0
    loads: LoadTables | None = None  # the load tables (:mod:`.load_tables`), None: the slopes only

    @property
    def shape(self) -> tuple:
        return tuple(a.size for a in self.axes)

    @property
    def output_names(self) -> tuple:
        return tuple(p + o for p in self.prefixes for o in OUTPUTS)

    @property
    def load_names(self) -> tuple:
        return tuple(p + n for p in self.prefixes for n in LOADS)

    def nodes(self) -> np.ndarray:
        """(nodes, axes) the node coordinates, C order."""
        grids = np.meshgrid(*[a.values for a in self.axes], indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)

    @cached_property
    def derivatives(self) -> Derivatives:
        """The node table (values, then the slopes raveled) and its spline derivatives along the
        axes (:mod:`.hermite`), by mask."""
        return Derivatives(self.axes, np.concatenate([self.values, self.slopes.reshape(len(self.values), -1)], axis=1))

    def interpolate(self, point, load=None, *, cubic: bool = True) -> np.ndarray:
        """The outputs at ``point`` (one value per axis, clamped to the grid) under ``load`` (W * 6,
        LOADS units), each wheel's quaternion normalised; the reference the FMU's C code is checked
        against: the node values and slopes interpolated (:mod:`.hermite`: cubic Hermite along each
        wheel's own travel, the values along the rack too, linear along the other axes;
        ``cubic=False``: multilinear along every axis, as before), plus slopes @ load, plus with load
        tables (:mod:`.load_tables`) the remainder their levels hold beyond the slopes."""
        nw, no = len(self.wheels), len(OUTPUTS)
        nl = 6 * nw
        y = np.zeros(nw * no)
        D = np.zeros((nw * no, nl))
        for k in range(nw):
            rows = slice(k * no, (k + 1) * no)
            srows = slice(nw * no + k * no * nl, nw * no + (k + 1) * no * nl)
            for n, mask, w in terms(self.axes, point, cubic_axes(nw, len(self.axes), k) if cubic else ()):
                y[rows] += w * self.derivatives[mask][n][rows]
            for n, mask, w in terms(self.axes, point, cubic_axes(nw, len(self.axes), k, False) if cubic else ()):
                D[rows] += w * self.derivatives[mask][n][srows].reshape(no, nl)
        if load is not None:
            load = np.asarray(load, float)
            y = y + D @ load
            if self.loads is not None:
                y = y + self.loads.remainders(point, load, cubic, D).ravel()
        for k in range(nw):
            q = y[k * no + 3: k * no + 7]
            y[k * no + 3: k * no + 7] = q / np.linalg.norm(q)
        return y


def grid_axes(model, travel_mm=DEFAULT_TRAVEL_MM, travel_nodes=DEFAULT_TRAVEL_NODES, rack_mm=DEFAULT_RACK_MM,
              rack_nodes=DEFAULT_RACK_NODES, source: str = "command line") -> tuple:
    """The grid's axes for ``model``: one wheel-travel axis per wheel, and rack travel when the
    model has a rack (a bushing connected to it). Raises ValueError naming the option that is wrong."""
    _check_range(travel_mm, travel_nodes, "--travel-mm", "--travel-nodes", source)
    axes = [Axis(model.channel_prefix(w) + TRAVEL_AXIS, np.linspace(travel_mm[0], travel_mm[1], int(travel_nodes)))
            for w in model.wheels]
    if has_rack(model):
        _check_range(rack_mm, rack_nodes, "--rack-mm", "--rack-nodes", source)
        axes.append(Axis(RACK_AXIS, np.linspace(rack_mm[0], rack_mm[1], int(rack_nodes))))
    n = int(np.prod([a.size for a in axes]))
    if n > MAX_NODES:
        raise ValueError(f"{source}: the grid has {n} nodes; expected at most {MAX_NODES} "
                         "(fewer --travel-nodes / --rack-nodes)")
    return tuple(axes)


def _check_range(rng, nodes, rname, nname, source):
    lo, hi = (float(v) for v in rng)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(f"{source}: {rname}: found {lo:g} {hi:g}; expected two finite numbers MIN < MAX (mm)")
    if int(nodes) != nodes or int(nodes) < 2:
        raise ValueError(f"{source}: {nname}: found {nodes}; expected a whole number of nodes >= 2")


def has_rack(model) -> bool:
    return any(b.side_a == "rack" for b in model.bushings)


def _load_case(model, travels, rack) -> LoadCase:
    """The node's load case: a pad under every wheel at its travel, a zero wheel-centre point load
    on every wheel (the structure the slopes refer to), the rack travel."""
    loads = tuple(PointLoad(w.carrier, w.centre) for w in model.wheels)
    tr = float(travels[0]) if not model.is_axle else {w.name: float(t) for w, t in zip(model.wheels, travels)}
    return LoadCase(loads=loads, rack_mm=float(rack), wheel_travel_mm=tr)


def _node_solves(model, axes, options, what="grid node"):
    """``(node, indices, result)`` of every node of ``axes`` in C order, each warm-started from its
    neighbour one cell back along the axis that last changed (as a sweep warm-starts from its
    previous step). Raises ValueError naming the node that did not converge."""
    shape = tuple(a.size for a in axes)
    nw = len(model.wheels)
    rack_axis = len(axes) > nw
    kept = {}  # results of the nodes a later node starts from (those at index 0 of the last axis)
    prev = None
    for n, idx in enumerate(np.ndindex(*shape)):
        start = prev
        if idx[-1] == 0:
            k = max((j for j in range(len(idx)) if idx[j] > 0), default=None)
            start = None if k is None else kept.get(tuple(idx[j] - (1 if j == k else 0) for j in range(len(idx))))
        travels = [axes[k].values[idx[k]] for k in range(nw)]
        rack = axes[-1].values[idx[-1]] if rack_axis else 0.0
        res = solve(model, _load_case(model, travels, rack), start=start, options=options)
        if not res.converged and start is not None:
            res = solve(model, _load_case(model, travels, rack), options=options)
        if not res.converged:
            where = ", ".join(f"{a.name}={a.values[i]:g}" for a, i in zip(axes, idx))
            raise ValueError(f"{model.file}: the solve at the {what} {where} did not converge ({res.message}); "
                             "expected a grid inside the model's travel (a smaller --travel-mm / --rack-mm)")
        prev = res
        if idx[-1] == 0:
            kept[idx] = res
        yield n, idx, res


def load_grid_axes(model, axes, travel_nodes=DEFAULT_LOAD_TRAVEL_NODES, rack_nodes=DEFAULT_LOAD_RACK_NODES,
                   source: str = "command line") -> tuple:
    """The load tables' grid: the maps' axes and ranges, ``travel_nodes`` per wheel travel and
    ``rack_nodes`` on the rack (``--load-travel-nodes``, ``--load-rack-nodes``)."""
    nw = len(model.wheels)
    out = []
    for k, a in enumerate(axes):
        n, opt = (travel_nodes, "--load-travel-nodes") if k < nw else (rack_nodes, "--load-rack-nodes")
        if int(n) != n or int(n) < 2:
            raise ValueError(f"{source}: {opt}: found {n}; expected a whole number of nodes >= 2")
        out.append(Axis(a.name, np.linspace(a.values[0], a.values[-1], int(n))))
    return tuple(out)


def tabulate(model, axes=None, *, solver_options: SolverOptions | None = None, progress=None,
             load_axes=None, load_levels: int = DEFAULT_LEVELS) -> Maps:
    """Solve ``model`` at every node of ``axes`` (default :func:`grid_axes`), in C order (see
    :func:`_node_solves`), and tabulate the loads (:func:`tabulate_loads`) on ``load_axes`` (default
    :func:`load_grid_axes`) at ``load_levels`` levels per channel (0: no load tables, the slopes
    only). Raises ValueError naming the node or the level that did not converge."""
    t0 = time.perf_counter()
    axes = grid_axes(model) if axes is None else tuple(axes)
    shape = tuple(a.size for a in axes)
    nw = len(model.wheels)
    n_nodes = int(np.prod(shape))
    no = len(OUTPUTS)
    values = np.zeros((n_nodes, nw * no))
    slopes = np.zeros((n_nodes, nw * no, 6 * nw))
    comp = np.zeros((n_nodes, 6 * nw, 6 * nw))
    pads = np.zeros((n_nodes, nw))
    options = solver_options or SolverOptions()
    loads = None
    check_levels(load_levels, "tabulate")
    if load_levels:
        load_axes = load_grid_axes(model, axes) if load_axes is None else tuple(load_axes)
        n_load = int(np.prod([a.size for a in load_axes]))
    else:
        n_load = 0
    total = n_nodes + n_load
    for n, idx, res in _node_solves(model, axes, options):
        values[n], slopes[n], comp[n], pads[n] = node_record(model, res)
        if progress is not None:
            progress(n + 1, total)
    if load_levels:
        loads = tabulate_loads(model, load_axes, load_levels, options,
                               None if progress is None else (lambda k, _: progress(n_nodes + k, total)))
    digest = hashlib.sha256(model.source_text.encode() + json.dumps(
        [[a.name, a.values.tolist()] for a in axes] + ([] if loads is None else [
            [a.name, a.values.tolist()] for a in loads.axes] + [int(load_levels)])).encode()).hexdigest()[:16]
    return Maps(model.name, str(model.file), tuple(w.name for w in model.wheels),
                tuple(model.channel_prefix(w) for w in model.wheels), tuple(w.side for w in model.wheels), axes,
                values, slopes, comp, pads, digest, time.perf_counter() - t0, loads)


def tabulate_loads(model, load_axes, n_levels: int, options: SolverOptions, progress=None) -> LoadTables:
    """The load tables (:mod:`.load_tables`): at every node of ``load_axes``, for every wheel and
    channel, the solves at the channel's levels, warm-started outward from the unloaded node, one
    level from the one before; on an axle the same solves give the coupling (the loaded wheel's
    slope along every other wheel's channel, the other wheels' change: their coupling factor).
    Raises ValueError naming the node, the wheel, the channel and the level whose solve did not
    converge."""
    from .load_tables import AMPLITUDES, coupling_factor, others
    nw = len(model.wheels)
    no = len(OUTPUTS)
    patterns = np.array([pattern_matrix(model, w) for w in model.wheels])
    check_basis(model, patterns)
    fr = level_fractions(n_levels)
    zero = int(np.argmin(np.abs(fr)))
    shape = tuple(a.size for a in load_axes)
    nn = int(np.prod(shape))
    table = np.zeros((nn, nw, no, 6, 2, len(fr)))
    coupling = np.zeros((nn, nw, nw - 1, no, 6, len(fr))) if nw > 1 else None
    psi = np.zeros((nn, nw, nw - 1, 6, 2, len(fr))) if nw > 1 else None
    if psi is not None:
        psi[..., 1, zero] = 1.0  # no load: psi(0) = 0, psi'(0) = 1
    cross = np.zeros((nn, nw, no, 6, 6, len(fr)))
    lev_all = AMPLITUDES[:, None] * fr[None, :]
    for n, idx, res0 in _node_solves(model, load_axes, options, "load-grid node"):
        point = [a.values[i] for a, i in zip(load_axes, idx)]
        y0 = outputs_of(model, res0)
        D0 = held_slopes(model, res0)
        for k in range(nw):
            own = slice(k * no, (k + 1) * no)
            for i in range(6):
                u = np.zeros(6 * nw)
                lin = D0[own, 6 * k: 6 * k + 6] @ patterns[k][:, i]  # the slopes' part, per unit of the channel
                for order in (range(zero + 1, len(fr)), range(zero - 1, -1, -1)):
                    start = res0
                    for j in order:
                        u[6 * k: 6 * k + 6] = patterns[k][:, i] * AMPLITUDES[i] * fr[j]
                        res = solve(model, loaded_case(model, point, u), start=start, options=options)
                        if not res.converged:
                            where = ", ".join(f"{a.name}={v:g}" for a, v in zip(load_axes, point))
                            raise ValueError(
                                f"{model.file}: the solve at the load-grid node {where}, wheel {model.wheels[k].name}, "
                                f"{LOAD_CHANNELS[i]} = {AMPLITUDES[i] * fr[j]:g} did not converge ({res.message}); "
                                "expected fewer --load-levels or a smaller grid range")
                        level = AMPLITUDES[i] * fr[j]
                        y, D = outputs_of(model, res), held_slopes(model, res)
                        table[n, k, :, i, 0, j] = y[own] - y0[own] - lin * level
                        table[n, k, :, i, 1, j] = D[own, 6 * k: 6 * k + 6] @ patterns[k][:, i] - lin
                        # the slope along the wheel's other channels at this level, over the node's
                        cross[n, k, :, i, :, j] = (D[own, 6 * k: 6 * k + 6] - D0[own, 6 * k: 6 * k + 6]) @ patterns[k]
                        cross[n, k, :, i, i, j] = 0.0
                        for p, o in enumerate(others(nw, k)):
                            # the loaded wheel's slope along o's channel i, over the unloaded node's
                            cols = slice(6 * o, 6 * o + 6)
                            coupling[n, k, p, :, i, j] = (D[own, cols] - D0[own, cols]) @ patterns[o][:, i]
                            # o's outputs under k's load: their coupling factor and its derivative
                            rows = slice(o * no, (o + 1) * no)
                            g0 = D0[rows, 6 * k: 6 * k + 6] @ patterns[k][:, i]
                            f = coupling_factor(y[rows] - y0[rows], g0)
                            df = coupling_factor(D[rows, 6 * k: 6 * k + 6] @ patterns[k][:, i], g0)
                            q = others(nw, o).index(k)
                            psi[n, o, q, i, :, j] = (level, 1.0) if np.isnan(f) else (f, df)
                        start = res
                # the bilinear term once: half the mixed derivative (central difference) off each table
                lv = lev_all[i]
                mixed = (cross[n, k, :, i, :, zero + 1] - cross[n, k, :, i, :, zero - 1]) / (lv[zero + 1] - lv[zero - 1])
                cross[n, k, :, i, :, :] -= 0.5 * mixed[:, :, None] * lv[None, None, :]
        if progress is not None:
            progress(n + 1, table.shape[0])
    # the derived outputs' rows exactly their centre coordinate's (as the FMU computes them), single precision
    cross = _cross_full(single(cross_stored(cross)), [w.side_sign for w in model.wheels])
    return LoadTables(load_axes, fr, patterns, table, coupling=coupling, psi=psi, cross=cross)


def held_slopes(model, res) -> np.ndarray:
    """(W outputs, 6 W) d output / d load (LOADS units) with the travels held, at a converged solve
    (its own tangent, the pads' stiffness included; see :class:`Maps`)."""
    nw = len(model.wheels)
    no = len(OUTPUTS)
    x = np.asarray(res.x, float)
    jac = kernel.jacobian if kernel.AVAILABLE else numpy_jacobian  # the same equations either way
    J_held = jac(model, x, res.action)[1]  # the node's own tangent: the pads' stiffness included
    C_carrier = wheel_compliance_numpy(res, None, False, tangent=J_held)  # rows: carrier X1Z2Y3 angles
    C_wheel = in_wheel_axes(model, x, None, C_carrier.copy())  # rows as the channels read them
    D = np.zeros((nw * no, 6 * nw))
    scale = np.tile(LOAD_SCALE, nw)
    for k, w in enumerate(model.wheels):
        st = res.wheel_states[w.name]
        q = np.array(quat_from_matrix(st.rotation))
        if q[3] < 0:
            q = -q
        s = w.side_sign
        rows_c = C_carrier[6 * k: 6 * k + 6] * scale  # per LOADS unit
        rows_w = C_wheel[6 * k: 6 * k + 6] * scale
        dq = _quat_rates(st.angles_rad, w.design_frame if w.spin_axis is not None else np.eye(3), q)
        r = k * no
        D[r: r + 3] = rows_c[:3]                       # centre x, y, z
        D[r + 3: r + 7] = dq @ np.deg2rad(rows_c[3:])  # the quaternion, first order
        D[r + 7: r + 10] = rows_c[:3]                  # dX, dY, dZ
        D[r + 10] = -s * rows_w[3]                     # dCamber = -side_sign rx (phi)
        D[r + 11] = -rows_w[4]                         # dSWA = -ry (theta)
        D[r + 12] = -s * rows_w[5]                     # dToe = -side_sign rz (psi)
        D[r + 13] = s * rows_c[1]                      # dTrack = side_sign dY
        D[r + 14] = rows_c[0]                          # dWheelbase = dX
    return D


def node_record(model, res):
    """(values, slopes, own compliance, pad forces) of one converged node solve (see :class:`Maps`)."""
    ch = res.kc_channels
    pad = np.array([ch.get(model.channel_prefix(w) + "pad_force_N", np.nan) for w in model.wheels])
    return outputs_of(model, res), held_slopes(model, res), wheel_compliance_matrix(res), pad


def _quat_rates(angles_rad, frame, q0) -> np.ndarray:
    """(4, 3) d quaternion / d carrier angle (rad) of the wheel frame ``R(angles) frame``, by
    central differences, on the branch of ``q0``."""
    out = np.zeros((4, 3))
    for j in range(3):
        qs = []
        for sgn in (1.0, -1.0):
            a = np.array(angles_rad, float)
            a[j] += sgn * _QUAT_H
            q = np.array(quat_from_matrix(matrix_from_angles(a) @ frame))
            qs.append(q if q @ q0 >= 0 else -q)
        out[:, j] = (qs[0] - qs[1]) / (2 * _QUAT_H)
    return out


# -- files ------------------------------------------------------------------------------------------
NODES_CSV = "nodes.csv"
SLOPES_CSV = "slopes.csv"
COMPLIANCE_CSV = "compliance.csv"
GRID_JSON = "grid.json"
LOAD_TABLES_CSV = "load_tables.csv"
LOAD_COUPLING_CSV = "load_coupling.csv"
LOAD_CROSS_CSV = "load_cross.csv"


def _f(v) -> str:
    return repr(float(v))


def compliance_columns(maps: Maps) -> list:
    """``<wheel a>.C_<row>_per_<wheel b>.<col>``: block (a, b) of the own compliance (a single
    corner: ``C_<row>_per_<col>``, the run's CSV names)."""
    out = []
    for pa in maps.prefixes:
        for r in ROWS:
            for pb in maps.prefixes:
                for c in COLS:
                    out.append(f"{pa}C_{r}_per_{c}" if len(maps.prefixes) == 1 else f"{pa}C_{r}_per_{pb}{c}")
    return out


def slope_columns(maps: Maps) -> list:
    return [f"d_{o}_per_{ld}" for o in maps.output_names for ld in maps.load_names]


def write_maps(maps: Maps, out_dir) -> Path:
    """``grid.json``, ``nodes.csv``, ``slopes.csv``, ``compliance.csv`` in ``out_dir`` (created).
    ``grid.json`` goes last (an earlier one first): a folder interrupted while writing has none."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / GRID_JSON).unlink(missing_ok=True)
    nodes = maps.nodes()
    axis_names = [a.name for a in maps.axes]
    pad_names = [p + "pad_force_N" for p in maps.prefixes]
    _write_table(out / NODES_CSV, axis_names + list(maps.output_names) + pad_names,
                 ([_f(v) for v in nodes[n]] + [_f(v) for v in maps.values[n]] + [_f(v) for v in maps.pad_force_N[n]]
                  for n in range(len(nodes))))
    _write_table(out / SLOPES_CSV, slope_columns(maps), ([_f(v) for v in row.ravel()] for row in maps.slopes))
    _write_table(out / COMPLIANCE_CSV, compliance_columns(maps), ([_f(v) for v in row.ravel()] for row in maps.compliance))
    lt = maps.loads
    for name in (LOAD_TABLES_CSV, LOAD_CROSS_CSV, LOAD_COUPLING_CSV):
        (out / name).unlink(missing_ok=True)
    if lt is not None:
        lnodes = np.stack([g.ravel() for g in np.meshgrid(*[a.values for a in lt.axes], indexing="ij")], axis=1)
        K = len(lt.fractions)
        _write_table(out / LOAD_TABLES_CSV, axis_names + load_table_columns(maps.prefixes, OUTPUTS, K),
                     ([_f(v) for v in lnodes[n]] + [_f(v) for v in lt.table[n].ravel()] for n in range(len(lnodes))))
        if lt.cross is not None:
            _write_table(out / LOAD_CROSS_CSV, axis_names + cross_column_names(maps.prefixes, STORED_OUTPUTS, K),
                         ([_f(v) for v in lnodes[n]] + [str(np.float32(v)) for v in cross_stored(lt.cross[n]).ravel()]
                          for n in range(len(lnodes))))
        if lt.coupling is not None:
            _write_table(out / LOAD_COUPLING_CSV, axis_names + coupling_column_names(maps.prefixes, OUTPUTS, K),
                         ([_f(v) for v in lnodes[n]] + [_f(v) for v in lt.coupling[n].ravel()]
                          + [_f(v) for v in lt.psi[n].ravel()] for n in range(len(lnodes))))
    grid = {
        "format": FORMAT,
        "model": {"name": maps.model_name, "file": maps.model_file, "digest": maps.digest},
        "wheels": [{"name": w, "prefix": p, "side": s} for w, p, s in zip(maps.wheels, maps.prefixes, maps.sides)],
        "axes": [{"name": a.name, "unit": "mm", "nodes": a.size, "values": a.values.tolist()} for a in maps.axes],
        "node_order": "C order over the axes (the last axis fastest): node = ravel_multi_index(indices, shape)",
        "shape": list(maps.shape),
        "drive": "displacement control: a stiff wheel pad (1e6 N/mm) holds each wheel's contact patch at its travel; "
                 "rack_mm moves the rack; nothing else applied (the spring preloads as designed)",
        "interpolation": INTERPOLATION,
        "outputs": list(maps.output_names),
        "loads": list(maps.load_names),
        "tables": {
            NODES_CSV: "per node: the axis values, every wheel's outputs (pose and channels) and its pad force",
            SLOPES_CSV: "per node: d output / d load with the travels held, rows the outputs, columns the loads",
            COMPLIANCE_CSV: "per node: the suspension's own 6 W x 6 W wheel-centre compliance (mm, deg per N, N*mm)",
            **({} if lt is None else {LOAD_TABLES_CSV: "per load-grid node: every wheel's outputs' increment and "
                                                       "derivative at each load level of each load channel"}),
            **({} if lt is None or lt.cross is None else {
                LOAD_CROSS_CSV: "per load-grid node: every wheel's slope change along each other load channel at each "
                                "level of each channel (the outputs the others follow from; single precision)"}),
            **({} if lt is None or lt.coupling is None else {
                LOAD_COUPLING_CSV: "per load-grid node (axles): every wheel's slope along each other wheel's channel "
                                   "at its own levels, and the other wheel's coupling factor at the other's levels"}),
        },
        "load_tables": None if lt is None else {
            "channels": [{"name": c, "unit": c.rsplit("_", 1)[1].replace("Nm", "N*m"), "amplitude": float(a),
                          "meaning": CHANNEL_TEXT[c]} for c, a in zip(LOAD_CHANNELS, lt.amplitudes)],
            "level_fractions": lt.fractions.tolist(),
            "patterns": {"rows": list(LOADS), "columns": list(LOAD_CHANNELS),
                         "per_wheel": [B.tolist() for B in lt.patterns]},
            "axes": [{"name": a.name, "unit": "mm", "nodes": a.size, "values": a.values.tolist()} for a in lt.axes],
            "shape": list(lt.shape),
            "interpolation": "a = B^-1 u per wheel; per channel cubic Hermite over the levels (beyond the end "
                             "levels the end level's tangent line), over the load grid as the slopes; channels summed",
            "cross": None if lt.cross is None else (
                "per wheel, channel i, other channel j: dG_ij(a_i) a_j, dG cubic Hermite over i's levels with the "
                "not-a-knot spline's derivatives, multilinear over the load grid's cell"),
            "coupling": None if lt.coupling is None else (
                "per wheel w, other wheel o, channel i: (G0 + dG(a_w,i)) psi(a_o,i) - G0 a_o,i, G0 w's slope along "
                "o's channel i (the slopes times B), dG linear over w's levels (held beyond), psi cubic Hermite over "
                "o's levels, both multilinear over the load grid's cell"),
        },
        "tabulate_s": maps.tabulate_s,
    }
    (out / GRID_JSON).write_text(json.dumps(grid, indent=2) + "\n")
    return out


def _write_table(path: Path, columns, rows) -> None:
    """A table of export-maps: the header ``node`` and ``columns``, then per node its number and
    its row (``rows``: the nodes' values as text, in node order)."""
    with open(path, "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["node"] + list(columns))
        for n, row in enumerate(rows):
            wr.writerow([n] + row)


def side_signs(sides) -> list:
    """The wheels' side signs (+1 left, -1 right) of their sides (``"left"``, ``"right"``)."""
    return [1.0 if sd == "left" else -1.0 for sd in sides]


def read_maps(maps_dir) -> Maps:
    """The :class:`Maps` written by :func:`write_maps`. Raises ConfigError naming the file and the
    field that is missing or wrong."""
    d = Path(maps_dir)
    gpath = d / GRID_JSON
    try:
        grid = json.loads(gpath.read_text())
    except OSError as e:
        raise ConfigError(gpath, None, None, f"no readable file ({e.strerror})", "the maps folder of export-maps") from None
    except ValueError as e:
        raise ConfigError(gpath, None, None, f"invalid JSON ({e})", "the grid.json of export-maps") from None
    if not isinstance(grid, dict) or grid.get("format") not in FORMATS_READ:
        raise ConfigError(gpath, None, "format", repr(grid.get("format") if isinstance(grid, dict) else grid),
                          " or ".join(map(repr, FORMATS_READ)))
    try:
        axes = tuple(Axis(a["name"], np.asarray(a["values"], float)) for a in grid["axes"])
        wheels = grid["wheels"]
        names = tuple(w["name"] for w in wheels)
        prefixes = tuple(w["prefix"] for w in wheels)
        sides = tuple(w["side"] for w in wheels)
        model = grid["model"]
    except (KeyError, TypeError) as e:
        raise ConfigError(gpath, None, str(e).strip("'"), "missing or malformed", "the fields export-maps writes") from None
    for k, a in enumerate(axes):
        if a.size < 2 or not np.all(np.diff(a.values) > 0):
            raise ConfigError(gpath, None, f"axes[{k}].values", f"{a.values.tolist()[:5]}...",
                              "at least two increasing node values")
    nw = len(names)
    n_nodes = int(np.prod([a.size for a in axes]))
    no = len(OUTPUTS)
    nodes = _read_table(d / NODES_CSV, n_nodes, 1 + len(axes) + nw * no + nw)
    slopes = _read_table(d / SLOPES_CSV, n_nodes, 1 + nw * no * 6 * nw)
    comp = _read_table(d / COMPLIANCE_CSV, n_nodes, 1 + 36 * nw * nw)
    m = Maps(model.get("name", ""), model.get("file", ""), names, prefixes, sides, axes,
             nodes[:, 1 + len(axes): 1 + len(axes) + nw * no], slopes[:, 1:].reshape(n_nodes, nw * no, 6 * nw),
             comp[:, 1:].reshape(n_nodes, 6 * nw, 6 * nw), nodes[:, -nw:], model.get("digest", ""),
             float(grid.get("tabulate_s", 0.0)), _read_load_tables(d, grid, axes, nw))
    expected = m.nodes()
    if not np.allclose(nodes[:, 1: 1 + len(axes)], expected, rtol=0, atol=1e-9):
        raise ConfigError(d / NODES_CSV, None, "axis columns", "node coordinates that differ from grid.json's axes",
                          "the nodes in C order over grid.json's axes")
    return m


def _read_load_tables(d: Path, grid: dict, axes, nw: int):
    """The :class:`LoadTables` of grid.json's ``load_tables`` and load_tables.csv (None without)."""
    gpath = d / GRID_JSON
    spec = grid.get("load_tables")
    if spec is None:
        return None
    try:
        fr = np.asarray(spec["level_fractions"], float)
        amps = np.asarray([c["amplitude"] for c in spec["channels"]], float)
        names = [c["name"] for c in spec["channels"]]
        patterns = np.asarray(spec["patterns"]["per_wheel"], float)
        laxes = tuple(Axis(a["name"], np.asarray(a["values"], float)) for a in spec["axes"])
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(gpath, None, "load_tables", f"missing or malformed ({e})", "the fields export-maps writes") from None
    if tuple(names) != LOAD_CHANNELS:
        raise ConfigError(gpath, None, "load_tables.channels", str(names), str(list(LOAD_CHANNELS)))
    if len(fr) < 3 or len(fr) % 2 == 0 or not np.all(np.diff(fr) > 0):
        raise ConfigError(gpath, None, "load_tables.level_fractions", str(fr.tolist()),
                          "an odd number (>= 3) of increasing fractions, zero among them")
    if patterns.shape != (nw, 6, 6):
        raise ConfigError(gpath, None, "load_tables.patterns.per_wheel", f"shape {patterns.shape}",
                          f"({nw}, 6, 6): one 6 x 6 matrix per wheel")
    if [a.name for a in laxes] != [a.name for a in axes] or any(
            a.size < 2 or not np.all(np.diff(a.values) > 0) for a in laxes):
        raise ConfigError(gpath, None, "load_tables.axes", str([a.name for a in laxes]),
                          "the grid's axes, each with at least two increasing node values")
    n = int(np.prod([a.size for a in laxes]))
    per = nw * len(OUTPUTS) * 6 * 2 * len(fr)
    t = _read_table(d / LOAD_TABLES_CSV, n, 1 + len(laxes) + per)
    coupling = psi = cross = None
    if grid.get("format") == FORMAT:  # /3: the cross tables, and on an axle the coupling
        K, no, ns = len(fr), len(OUTPUTS), len(STORED_OUTPUTS)
        x = _read_table(d / LOAD_CROSS_CSV, n, 1 + len(laxes) + nw * ns * 6 * 5 * K)[:, 1 + len(laxes):]
        cross = _cross_full(single(x).reshape(n, nw, ns, 6, 5, K), side_signs(w["side"] for w in grid["wheels"]))
        if nw > 1:
            nc, npsi = nw * (nw - 1) * no * 6 * K, nw * (nw - 1) * 6 * 2 * K
            c = _read_table(d / LOAD_COUPLING_CSV, n, 1 + len(laxes) + nc + npsi)[:, 1 + len(laxes):]
            coupling = c[:, :nc].reshape(n, nw, nw - 1, no, 6, K)
            psi = c[:, nc:].reshape(n, nw, nw - 1, 6, 2, K)
    return LoadTables(laxes, fr, patterns, t[:, 1 + len(laxes):].reshape(n, nw, len(OUTPUTS), 6, 2, len(fr)), amps,
                      coupling, psi, cross)


def cross_stored(cross) -> np.ndarray:
    """(..., W, len(STORED_OUTPUTS), 6, 5, K) the cross tables of the outputs the others follow
    from and the channels j != i, from (..., W, len(OUTPUTS), 6, 6, K)."""
    rows = [OUTPUTS.index(o) for o in STORED_OUTPUTS]
    c = np.asarray(cross)[..., rows, :, :, :]
    return np.stack([np.delete(c[..., i, :, :], i, axis=-2) for i in range(6)], axis=-3)


def _cross_full(stored, signs) -> np.ndarray:
    """The inverse of :func:`cross_stored`: the derived outputs' rows from their centre
    coordinate's (:data:`DERIVED_OUTPUTS`, ``signs`` the wheels' side signs), zero for j = i."""
    sh = stored.shape
    full = np.zeros(sh[:-4] + (len(OUTPUTS), 6, 6, sh[-1]))
    for r, o in enumerate(STORED_OUTPUTS):
        for i in range(6):
            full[..., OUTPUTS.index(o), i, [j for j in range(6) if j != i], :] = stored[..., r, i, :, :]
    for o, (src, sided) in DERIVED_OUTPUTS.items():
        for k, sg in enumerate(signs):
            full[:, k, OUTPUTS.index(o)] = (sg if sided else 1.0) * full[:, k, OUTPUTS.index(src)]
    return full


def _read_table(path: Path, rows: int, cols: int) -> np.ndarray:
    try:
        with open(path, newline="") as fh:
            data = list(csv.reader(fh))
    except OSError as e:
        raise ConfigError(path, None, None, f"no readable file ({e.strerror})", "a table of export-maps") from None
    body = data[1:]
    if len(body) != rows:
        raise ConfigError(path, None, "rows", f"{len(body)} node rows", f"{rows} (one per node of grid.json)")
    for i, row in enumerate(body):
        if len(row) != cols:
            raise ConfigError(path, i + 2, "columns", f"{len(row)} values", f"{cols}")
    try:
        return np.array(body, float)
    except ValueError as e:
        raise ConfigError(path, None, "values", f"a value that is not a number ({e})", "numbers") from None


def loaded_case(model, point, load=None) -> LoadCase:
    """The load case of a node at ``point`` (the travels, then the rack) plus ``load`` (W * 6 in
    LOADS units) at the wheel centres: what the maps' outputs at ``point`` under ``load`` stand for."""
    nw = len(model.wheels)
    point = [float(v) for v in point]
    L = np.zeros((nw, 6)) if load is None else np.asarray(load, float).reshape(nw, 6)
    base = _load_case(model, point[:nw], point[nw] if len(point) > nw else 0.0)
    loads = tuple(PointLoad(w.carrier, w.centre, tuple(L[k, :3]), tuple(L[k, 3:] * LOAD_SCALE[3:]))
                  for k, w in enumerate(model.wheels))
    return LoadCase(loads=loads, rack_mm=base.rack_mm, wheel_travel_mm=base.wheel_travel_mm)


def outputs_of(model, res) -> np.ndarray:
    """The outputs (:class:`Maps` layout) of a solve: every wheel's pose (the quaternion with
    w >= 0) and channels."""
    out = np.zeros(len(model.wheels) * len(OUTPUTS))
    ch = res.kc_channels
    for k, w in enumerate(model.wheels):
        st = res.wheel_states[w.name]
        q = np.array(quat_from_matrix(st.rotation))
        o = k * len(OUTPUTS)
        out[o: o + 3] = st.centre_mm
        out[o + 3: o + 7] = q if q[3] >= 0 else -q
        out[o + 7: o + len(OUTPUTS)] = [ch[model.channel_prefix(w) + c] for c in CHANNELS]
    return out


def solve_outputs(model, point, load=None, *, start=None, solver_options: SolverOptions | None = None):
    """The outputs (:class:`Maps` layout) of the library's full solve at ``point`` (one value per
    grid axis: the travels, then the rack) under ``load`` (W * 6 in LOADS units, at the wheel
    centres): what the maps approximate. Returns ``(outputs, SolveResult)``; raises ValueError
    when the solve does not converge."""
    res = solve(model, loaded_case(model, point, load), start=start, options=solver_options or SolverOptions())
    if not res.converged:
        L = np.zeros(6 * len(model.wheels)) if load is None else np.asarray(load, float).ravel()
        raise ValueError(f"{model.file}: the solve at {list(point)} under {L.tolist()} did not converge ({res.message})")
    return outputs_of(model, res), res


def output_errors(maps: Maps, approx, exact) -> dict:
    """Per state the largest error over the wheels: ``centre_mm`` (the wheel centre, per
    component), ``camber_deg``, ``toe_deg``, ``swa_deg``. ``approx``, ``exact``: (states, outputs)."""
    nw, no = len(maps.wheels), len(OUTPUTS)
    d = np.abs(np.asarray(approx, float) - np.asarray(exact, float)).reshape(-1, nw, no)
    return {"centre_mm": d[:, :, 0:3].max(axis=(1, 2)), "camber_deg": d[:, :, OUTPUTS.index("dCamber_deg")].max(axis=1),
            "toe_deg": d[:, :, OUTPUTS.index("dToe_deg")].max(axis=1), "swa_deg": d[:, :, OUTPUTS.index("dSWA_deg")].max(axis=1)}


SEQUENCE_AMPLITUDES = np.array([6000.0, 4000.0, 4709.0, 1280.0, 1920.0, 200.0])
"""Per wheel the largest |load| of the bundled sequences, LOADS units, as wheel-centre wrenches:
Fx 6 kN (longitudinal_braking.yaml), Fy 4 kN (lateral.yaml), Fz the 4709 N static load, Mz
200 N*m (aligning_torque.yaml), and the moments about X and Y that the 6 kN and 4 kN contact-patch
forces carry to the wheel centre 320 mm above (Mx 1280 N*m, My 1920 N*m)."""


def random_states(maps: Maps, n: int, load_fraction: float, seed: int = 0):
    """``n`` uniform random points inside the grid and wheel-centre loads uniform in
    +-``load_fraction`` * :data:`SEQUENCE_AMPLITUDES` on every wheel: ``(points, loads)``."""
    rng = np.random.default_rng(seed)
    lo = np.array([a.values[0] for a in maps.axes])
    hi = np.array([a.values[-1] for a in maps.axes])
    pts = rng.uniform(lo, hi, (n, len(maps.axes)))
    amp = np.tile(SEQUENCE_AMPLITUDES, len(maps.wheels)) * float(load_fraction)
    return pts, rng.uniform(-1.0, 1.0, (n, amp.size)) * amp
