"""The model's own equations as C constants for the FMU (docs/fmu.md, "The model's equations").

:func:`equations_header` writes the arrays the library's compiled residual takes
(:func:`virtual_kc.solver.kernel.model_args`: every element a bushing between two entities, its
curves as piecewise quintics, the spring rods), the action the FMU's inputs apply (each component
of :class:`virtual_kc.model.equations.Action` its base value plus a gain times one input, found
from :func:`virtual_kc.maps.maps.loaded_case` and checked to be exactly that), the state solved at
the inputs' start values, the solver's tolerances and, per wheel, what its outputs are read from
(its carrier, centre, side and design wheel frame). ``kc_solve.h`` solves with them.

A model with friction elements is left out (:func:`equations_unsupported`): their state depends on
the load history (:mod:`virtual_kc.solver.friction`), which an FMU answering each step's inputs
does not have.
"""
from __future__ import annotations

import numpy as np

from ..solver import friction, kernel
from ..solver.loads import to_action
from ..solver.newton import SolverOptions, moment_mask, tolerances
from .maps import OUTPUTS, SEQUENCE_AMPLITUDES, loaded_case, solve_outputs

# kc_solve.h's layout of the outputs per wheel (kc_outputs_of): checked against maps.OUTPUTS
_C_OUTPUTS = ("centre_x_mm", "centre_y_mm", "centre_z_mm", "q_x", "q_y", "q_z", "q_w", "dX_mm", "dY_mm", "dZ_mm",
              "dCamber_deg", "dSWA_deg", "dToe_deg", "dTrack_mm", "dWheelbase_mm")


FMU_TOL_N = 1e-3
"""N: the FMU's force and axial balance tolerance (the library's default is 1e-5). A wheel-centre
compliance of at most 0.01 mm/N turns it into 1e-5 mm; tests/test_fmu.py checks the FMU against the
library's solves to 1e-4 mm and 1e-5 deg."""
FMU_TOL_NMM = 1.0
"""N*mm: the FMU's moment balance tolerance (the library's default is 1e-5)."""


def equations_unsupported(model) -> str | None:
    """Why ``model``'s equations cannot go into an FMU, or None when they can."""
    if friction.layout_of(model) is not None:
        return "it has friction elements, whose state depends on the load history (docs/friction.md)"
    return None


def _action_vector(action) -> np.ndarray:
    """An action's inputs-dependent part flattened as kc_solve.h reads it: load forces, load
    moments, pad targets, rack travel."""
    return np.concatenate([np.asarray(action.load_force_N, float).ravel(),
                           np.asarray(action.load_moment_Nmm, float).ravel(),
                           np.asarray(action.act_target_mm, float).ravel(), [float(action.rack_mm)]])


def _action_of(model, n_axes: int, u) -> object:
    nw = len(model.wheels)
    return to_action(model, loaded_case(model, u[:n_axes], np.asarray(u[n_axes:], float).reshape(nw, 6)))


def action_map(model, n_axes: int):
    """``(base, input, gain, action)``: per action component its value at zero inputs, the input it
    follows (-1: none) and its gain, and the action at zero inputs. Raises ValueError when the
    action is not of that form (then the FMU could not apply it)."""
    nw = len(model.wheels)
    n_in = n_axes + 6 * nw
    a0 = _action_of(model, n_axes, np.zeros(n_in))
    base = _action_vector(a0)
    inp = np.full(base.size, -1, int)
    gain = np.zeros(base.size)
    for i in range(n_in):
        u = np.zeros(n_in)
        u[i] = 1.0
        ai = _action_of(model, n_axes, u)
        for name in ("load_entity", "act_entity"):
            if not np.array_equal(getattr(ai, name), getattr(a0, name)):
                raise ValueError(f"input {i} changes the action's {name}")
        g = _action_vector(ai) - base
        for c in np.flatnonzero(g):
            if inp[c] >= 0:
                raise ValueError(f"the action's component {c} follows two inputs ({inp[c]} and {i})")
            inp[c], gain[c] = i, g[c]
    rng = np.random.default_rng(0)
    u = rng.uniform(-1.0, 1.0, n_in) * 100.0
    want = _action_vector(_action_of(model, n_axes, u))
    got = base + np.where(inp >= 0, gain * u[np.maximum(inp, 0)], 0.0)
    if not np.allclose(got, want, rtol=1e-12, atol=1e-9):
        raise ValueError("the action is not its base plus a gain times one input per component")
    return base, inp, gain, a0


def input_scales(axes, n_wheels: int) -> np.ndarray:
    """Per FMU input the scale its changes are measured in (the predictor of kc_solve.h): a grid
    axis' span, a load's amplitude in the bundled sequences."""
    spans = [max(float(a.values[-1] - a.values[0]), 1.0) for a in axes]
    return np.concatenate([spans, np.tile(SEQUENCE_AMPLITUDES, n_wheels)])


def group_graph(L) -> list:
    """Per column group (each entity's six coordinates, then each spring rod's axial deformation)
    the set of groups its rows and columns of the Jacobian touch:
    a bushing joins its sides' entities, the rods that scale its arms and the rods that read its
    force; a rod joins its own entity. A superset of the Jacobian's block pattern (symmetric)."""
    nE, nR = L.n_entities, L.n_rods
    adj = [set([g]) for g in range(nE + nR)]
    se, su = np.asarray(L.side_entity), np.asarray(L.side_ua)
    end2, rod_ent = np.asarray(L.rod_end2_bushing), np.asarray(L.rod_entity)
    for k in range(se.shape[0]):
        members = {int(e) for e in se[k] if e < nE} | {nE + int(r) for r in su[k] if r < nR}
        members |= {nE + r for r in range(nR) if end2[r] == k}
        for a in members:
            adj[a] |= members
    for r in range(nR):
        if rod_ent[r] < nE:
            adj[nE + r].add(int(rod_ent[r]))
            adj[int(rod_ent[r])].add(nE + r)
    return adj


def sparse_lu_pattern(L):
    """``(order, starts, rows, flops)``: a pivot order of the unknowns (groups by minimum degree on
    :func:`group_graph`, each group's unknowns in turn) and, per pivot, the unknowns after it in the
    order whose rows (and, the pattern being symmetric, columns) the elimination touches, fill
    included: what kc_solve.h's sparse LU factorisation runs over."""
    nE, nR = L.n_entities, L.n_rods
    size = [6] * nE + [1] * nR
    first = np.concatenate([[0], np.cumsum(size)]).astype(int)
    graph = [set(a) - {g} for g, a in enumerate(group_graph(L))]
    alive = set(range(nE + nR))
    order_groups, later = [], []
    while alive:  # minimum degree (by unknowns), ties by index: deterministic
        g = min(alive, key=lambda v: (sum(size[u] for u in graph[v] & alive), v))
        nb = graph[g] & alive
        for a in nb:
            graph[a] |= nb - {a}
        order_groups.append(g)
        later.append(sorted(nb))
        alive.remove(g)
    order, rows = [], []
    for g, nb in zip(order_groups, later):
        tail = [u for h in nb for u in range(first[h], first[h + 1])]
        own = list(range(first[g], first[g + 1]))
        for t, v in enumerate(own):
            order.append(v)
            rows.append(own[t + 1:] + tail)
    starts = np.concatenate([[0], np.cumsum([len(r) for r in rows])]).astype(int)
    flops = int(sum(len(r) * len(r) for r in rows))
    return np.array(order, int), starts, np.array([u for r in rows for u in r] + [0], int), flops


def compact_lu_layout(order, starts, rows) -> tuple:
    """The compressed storage kc_solve.h factorises in (:func:`sparse_lu_pattern`'s pattern, the
    entries of the dense array's rows gathered, each pivot's entries together): per pivot k, at
    ``k + 2 * starts[k]``, its diagonal entry, then its row's entries at the columns ``rows(k)``
    (U), then its column's entries at those rows (L). Returns ``(gather, upd_starts, upd)``:
    ``gather[i]`` the dense array's index (row * n + column) of entry i; for pivot k and its
    rows' entries a, b (in ``rows(k)``), ``upd[upd_starts[k] + a * n_k + b]`` the entry that
    the elimination updates by L[a] U[b], the entry of (rows(k)[a], rows(k)[b]); the same
    operations in the same order as the dense array's, so the same values."""
    order = [int(v) for v in order]
    n = len(order)
    kpos = {v: k for k, v in enumerate(order)}
    rows_k = [[int(u) for u in rows[starts[k]:starts[k + 1]]] for k in range(n)]
    where = [{u: a for a, u in enumerate(r)} for r in rows_k]
    vstart = [k + 2 * int(starts[k]) for k in range(n)]

    def entry(i, j):
        ki, kj = kpos[i], kpos[j]
        if i == j:
            return vstart[ki]
        if ki < kj:  # row i's U entry at column j
            return vstart[ki] + 1 + where[ki][j]
        return vstart[kj] + 1 + len(rows_k[kj]) + where[kj][i]  # column j's L entry at row i

    gather = []
    for k, p in enumerate(order):
        gather.append(p * n + p)
        gather += [p * n + u for u in rows_k[k]]
        gather += [u * n + p for u in rows_k[k]]
    upd, upd_starts = [], [0]
    for k in range(n):
        r = rows_k[k]
        upd += [entry(i, j) for i in r for j in r]
        upd_starts.append(len(upd))
    return np.array(gather, int), np.array(upd_starts, int), np.array(upd + [0], int)


def segment_degrees(coeffs) -> np.ndarray:
    """Per segment of a curve table (coefficients ``(..., 6)``, constant term first) the power of
    its highest non-zero coefficient (0 for a constant or zero segment): where kc_solve.h's
    Horner evaluation starts."""
    c = np.asarray(coeffs, float).reshape(-1, 6)
    nz = c != 0.0
    return np.where(nz.any(axis=1), 5 - np.argmax(nz[:, ::-1], axis=1), 0).astype(int)


def equations_header(model, axes, c_array) -> str:
    """The C constants of ``model``'s equations (module docstring) for an FMU whose inputs are the
    grid axes ``axes`` then every wheel's wheel-centre wrench. ``c_array(name, ctype, values)``
    writes one array. Raises ValueError when the model's equations cannot go into an FMU."""
    why = equations_unsupported(model)
    if why:
        raise ValueError(f"{model.file}: the model's equations cannot go into the FMU: {why}")
    if tuple(OUTPUTS) != _C_OUTPUTS:
        raise ValueError("maps.OUTPUTS is not the layout kc_solve.h writes")
    L = model.layout
    (nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rk, ro, rco, rod_preload,
     rod_entity, rod_end2, rod_sign, rod_axis, rack_axis, shift) = kernel.model_args(model)
    nE, nR = int(nE), int(nR)
    nBu = side_entity.shape[0]
    nk = knots.shape[1]
    if origins.shape[1] != nk + 1 or coeffs.shape[1:] != (nk + 1, 6) or ref.shape != (nE + 2, 3):
        raise ValueError("the model's curve tables are not of the layout kc_solve.h reads")
    nrk = rk.shape[1] if nR else 0
    n_axes = len(axes)
    nw = len(model.wheels)
    base, inp, gain, a0 = action_map(model, n_axes)
    nL, nA = len(a0.load_entity), len(a0.act_entity)
    # the state the FMU starts from: solved at its inputs' start values (fmu.data_header's
    # KC_INPUT_START, zero travels, rack and loads)
    _, res = solve_outputs(model, np.zeros(n_axes), np.zeros((nw, 6)))
    tol_N, tol_Nmm = tolerances(model, SolverOptions(tol_N=FMU_TOL_N, tol_Nmm=FMU_TOL_NMM))
    order, sstart, srows, _ = sparse_lu_pattern(L)
    gather, ustart, upd = compact_lu_layout(order, sstart, srows)
    wheel_entity, side, centre_rel, centre, frame, spin, static = [], [], [], [], [], [], []
    for w in model.wheels:
        e = model.entity_index(w.carrier)
        wheel_entity.append(e)
        side.append(float(w.side_sign))
        c = np.asarray(model.hardpoints[w.centre], float)
        centre.append(c)
        centre_rel.append(c - ref[e])
        frame.append(np.asarray(w.design_frame if w.spin_axis is not None else np.eye(3), float).ravel())
        spin.append(int(w.spin_axis is not None))
        static.append(w.static_angles_deg if w.spin_axis is not None else (0.0, 0.0))
    z = np.zeros(1)
    parts = ["/* the model's equations (virtual_kc/maps/equations.py, kc_solve.h) */\n",
             f"#define KC_EQUATIONS 1\n#define KC_NE {nE}\n#define KC_NR {nR}\n#define KC_NBU {nBu}\n",
             f"#define KC_NL {nL}\n#define KC_NA {nA}\n#define KC_M_NK {nk}\n#define KC_M_NRK {nrk}\n",
             f"#define KC_HAS_SHIFT {int(shift.shape[0] > 0)}\n",
             f"#define KC_TOL_N {float(tol_N)!r}\n#define KC_TOL_NMM {float(tol_Nmm)!r}\n",
             f"#define KC_M_PRELOAD {float(a0.preload_factor)!r}\n",
             c_array("KC_M_REF", "double", ref.ravel()),
             c_array("KC_M_SIDE_ENTITY", "int", side_entity.ravel()),
             c_array("KC_M_SIDE_UA", "int", side_ua.ravel()),
             c_array("KC_M_SIDE_INV_LEN", "double", side_inv_len.ravel()),
             c_array("KC_M_REL", "double", rel.ravel()),
             c_array("KC_M_RB", "double", Rb.ravel()),
             c_array("KC_M_KNOTS", "double", knots.ravel() if knots.size else z),
             c_array("KC_M_ORIGINS", "double", origins.ravel()),
             c_array("KC_M_COEFFS", "double", coeffs.ravel()),
             c_array("KC_M_DEGREE", "int", segment_degrees(coeffs)),
             c_array("KC_M_RKNOTS", "double", rk.ravel() if rk.size else z),
             c_array("KC_M_RORIGINS", "double", ro.ravel() if ro.size else z),
             c_array("KC_M_RCOEFFS", "double", rco.ravel() if rco.size else z),
             c_array("KC_M_RDEGREE", "int", segment_degrees(rco) if rco.size else z),
             c_array("KC_M_ROD_PRELOAD", "double", rod_preload.ravel() if nR else z),
             c_array("KC_M_ROD_ENTITY", "int", rod_entity.ravel() if nR else z),
             c_array("KC_M_ROD_END2", "int", rod_end2.ravel() if nR else z),
             c_array("KC_M_ROD_SIGN", "double", rod_sign.ravel() if nR else z),
             c_array("KC_M_ROD_AXIS", "double", rod_axis.ravel() if nR else z),
             c_array("KC_M_RACK_AXIS", "double", np.asarray(rack_axis, float).ravel()),
             c_array("KC_M_SHIFT", "double", shift.ravel() if shift.size else z),
             c_array("KC_M_LOAD_ENTITY", "int", a0.load_entity if nL else z),
             c_array("KC_M_LOAD_REL", "double", np.asarray(a0.load_rel_mm).ravel() if nL else z),
             c_array("KC_M_ACT_ENTITY", "int", a0.act_entity if nA else z),
             c_array("KC_M_ACT_REL", "double", np.asarray(a0.act_rel_mm).ravel() if nA else z),
             c_array("KC_M_ACT_DIR", "double", np.asarray(a0.act_dir).ravel() if nA else z),
             c_array("KC_M_ACT_RATE", "double", np.asarray(a0.act_rate_N_per_mm).ravel() if nA else z),
             c_array("KC_M_ACTION_BASE", "double", base),
             c_array("KC_M_ACTION_INPUT", "int", inp),
             c_array("KC_M_ACTION_GAIN", "double", gain),
             c_array("KC_M_MOMENT_ROW", "int", moment_mask(model).astype(int)),
             c_array("KC_M_X0", "double", np.asarray(res.x, float)),
             c_array("KC_S_ORDER", "int", order), c_array("KC_S_START", "int", sstart),
             c_array("KC_S_ROWS", "int", srows),
             f"#define KC_S_NV {len(gather)}\n",
             c_array("KC_S_GATHER", "int", gather), c_array("KC_S_USTART", "int", ustart),
             c_array("KC_S_UPD", "int", upd),
             c_array("KC_M_INPUT_SCALE", "double", input_scales(axes, nw)),
             c_array("KC_M_WHEEL_ENTITY", "int", wheel_entity),
             c_array("KC_M_WHEEL_SIDE", "double", side),
             c_array("KC_M_WHEEL_CENTRE", "double", np.ravel(centre)),
             c_array("KC_M_WHEEL_CENTRE_REL", "double", np.ravel(centre_rel)),
             c_array("KC_M_WHEEL_FRAME", "double", np.ravel(frame)),
             c_array("KC_M_WHEEL_SPIN", "int", spin),
             c_array("KC_M_WHEEL_STATIC", "double", np.ravel(static))]
    return "".join(parts)


__all__ = ["FMU_TOL_N", "FMU_TOL_NMM", "equations_unsupported", "action_map", "input_scales", "group_graph",
           "sparse_lu_pattern", "compact_lu_layout", "segment_degrees", "equations_header"]
