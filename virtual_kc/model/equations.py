"""The equilibrium equations f(U) = 0, evaluated for many states at once.

Form chosen: **the equilibrium of each element plus each spring rod's axial balance** (body-wise),
rather than the paper's global-plus-internal form (Eq. 13-17). The two are linear combinations of
each other, but the body-wise form is the same for every topology: nothing here knows about a
double wishbone. For each entity (rigid body or spring rod) six equations say that the wrenches of
its bushings and of the external loads on it sum to zero, about its current reference point; for
each spring rod one more equation says that the axial component of the force its end-2 bushing
puts on it equals the rod's axial force Fa(ua). This is the signed form: the paper's Eq. 88-89 balance
the *magnitude* of the bushing force, which loses the sign of a rod in tension.

Unknowns per entity (Eq. 8): translation of the reference point (mm) and X1Z2Y3 rotation angles
(rad); per spring rod its axial deformation ua (mm, positive in compression). Residual rows are in N
(force balances, axial balances) and N*mm (moment balances).

Bushing model: deflection is side B relative to side A, in the bushing's local frame attached to
side A (translations in mm, X1Z2Y3 angles of the relative rotation in deg). The restoring wrench acts
on B as (-F, -M) at B's attachment point and on A as (+F, +M + d x F) at A's point, so every bushing
is itself in equilibrium and the chassis reactions balance the applied loads exactly.

All functions take states of shape (B, N), real or complex: the complex step (``jacobian``) gives
the exact Jacobian from one batched call.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .rotations import angles_from_matrix, matrix_from_angles

COMPLEX_STEP = 1e-30


@dataclass(frozen=True, eq=False)
class Action:
    """The numeric form of what is applied to the model, all in config units.

    Point loads act on an entity at a point that moves with it; force and moment directions stay
    fixed in the vehicle frame. Actuators are stiff springs to ground along a fixed direction whose
    ground end is prescribed (displacement control, like a K&C rig's wheel pad).
    """

    load_entity: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # (nL,)
    load_rel_mm: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (nL, 3) from entity ref
    load_force_N: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    load_moment_Nmm: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    rack_mm: float = 0.0
    preload_factor: float = 0.0
    act_entity: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    act_rel_mm: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    act_dir: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    act_rate_N_per_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    act_target_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def blend(self, other: "Action", lam: float) -> "Action":
        """(1 - lam) * self + lam * other, for load stepping. Both must have the same structure."""
        if lam == 1.0:
            return other  # the end of the ramp (every one-step solve): exactly the target
        a = 1.0 - lam
        return Action(
            other.load_entity, other.load_rel_mm,
            a * self.load_force_N + lam * other.load_force_N,
            a * self.load_moment_Nmm + lam * other.load_moment_Nmm,
            a * self.rack_mm + lam * other.rack_mm,
            a * self.preload_factor + lam * other.preload_factor,
            other.act_entity, other.act_rel_mm, other.act_dir, other.act_rate_N_per_mm,
            a * self.act_target_mm + lam * other.act_target_mm)

    def same_structure(self, other: "Action") -> bool:
        return (_same(self.load_entity, other.load_entity) and _same(self.load_rel_mm, other.load_rel_mm)
                and _same(self.act_entity, other.act_entity) and _same(self.act_rel_mm, other.act_rel_mm)
                and _same(self.act_dir, other.act_dir)
                and _same(self.act_rate_N_per_mm, other.act_rate_N_per_mm))

    def zero_like(self) -> "Action":
        """The same structure with nothing applied (loads, rack, preload zero; actuators at rest)."""
        z = np.zeros_like
        return Action(self.load_entity, self.load_rel_mm, z(self.load_force_N), z(self.load_moment_Nmm), 0.0, 0.0,
                      self.act_entity, self.act_rel_mm, self.act_dir, self.act_rate_N_per_mm, z(self.act_target_mm))


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.array_equal`` for two arrays, without its conversions (called on every warm start)."""
    return a is b or (a.shape == b.shape and bool((a == b).all()))


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def evaluate(model, U, action: Action, details: bool = False):
    """Residual f(U) for states ``U`` of shape (B, N). Returns (B, N), or (f, details) if asked.

    ``details`` holds the intermediate quantities (poses, bushing deflections and wrenches, rod
    forces, chassis loads) that post-processing reports, so the physics lives in one place only.
    """
    L = model.layout
    nE, nR = L.n_entities, L.n_rods
    B = U.shape[0]
    dt = U.dtype
    pose = U[:, : 6 * nE].reshape(B, nE, 6)
    ua = U[:, 6 * nE:]
    # Extended entity arrays: rows nE (chassis) and nE+1 (rack) have prescribed poses.
    trans = np.zeros((B, nE + 2, 3), dtype=dt)
    trans[:, :nE] = pose[..., :3]
    trans[:, nE + 1] = action.rack_mm * model.rack_axis
    R = np.empty((B, nE + 2, 3, 3), dtype=dt)
    R[:, :nE] = matrix_from_angles(pose[..., 3:])
    R[:, nE:] = np.eye(3)
    ua_ext = np.concatenate([ua, np.zeros((B, 1), dtype=dt)], axis=1)
    centre = L.ref_mm + trans  # (B, nE+2, 3) current reference points

    # Bushing attachment points on both sides.
    se = L.side_entity  # (nBu, 2)
    Rs = R[:, se]  # (B, nBu, 2, 3, 3)
    scale = 1.0 - ua_ext[:, L.side_ua] * L.side_inv_len  # (B, nBu, 2)
    arm = scale[..., None] * np.einsum("bksij,ksj->bksi", Rs, L.bushing_rel_mm)  # from entity centre
    x = centre[:, se] + arm  # (B, nBu, 2, 3)
    d = x[:, :, 1] - x[:, :, 0]
    E = Rs[:, :, 0] @ L.bushing_R  # (B, nBu, 3, 3) local frame on side A
    d_loc = np.einsum("bkji,bkj->bki", E, d)
    Rrel = np.swapaxes(E, -1, -2) @ (Rs[:, :, 1] @ L.bushing_R)
    ang_deg = angles_from_matrix(Rrel) * (180.0 / np.pi)
    q = np.concatenate([d_loc, ang_deg], axis=-1)  # (B, nBu, 6)
    if L.has_shift:  # the steering gear: its axial deflection is relative to the commanded rack travel
        q = q - action.rack_mm * L.bushing_shift
    f_loc = L.bushing_curves.evaluate(q.reshape(B, -1)).reshape(q.shape)
    Fg = np.einsum("bkij,bkj->bki", E, f_loc[..., :3])
    Mg = np.einsum("bkij,bkj->bki", E, f_loc[..., 3:])
    # Wrenches on the two sides, moments about each side's entity centre.
    F_side = np.stack([Fg, -Fg], axis=2)  # (B, nBu, 2, 3)
    M_side = np.stack([Mg + _cross(d, Fg), -Mg], axis=2)
    M_side = M_side + _cross(arm, F_side)
    W_side = np.concatenate([F_side, M_side], axis=-1)  # (B, nBu, 2, 6)
    W = np.einsum("eks,bksj->bej", L.incidence, W_side)  # (B, nE+2, 6)

    # External point loads.
    if len(action.load_entity):
        le = action.load_entity
        larm = np.einsum("blij,lj->bli", R[:, le], action.load_rel_mm)
        Fl = np.broadcast_to(action.load_force_N, larm.shape)
        Ml = action.load_moment_Nmm + _cross(larm, Fl)
        Wl = np.concatenate([Fl, Ml], axis=-1)
        onehot = np.zeros((nE + 2, len(le)))
        onehot[le, np.arange(len(le))] = 1.0
        W = W + np.einsum("el,blj->bej", onehot, Wl)
    # Displacement-control actuators (stiff springs to ground).
    act_force = None
    if len(action.act_entity):
        ae = action.act_entity
        aarm = np.einsum("blij,lj->bli", R[:, ae], action.act_rel_mm)
        disp = np.einsum("bli,li->bl", centre[:, ae] + aarm - (L.ref_mm[ae] + action.act_rel_mm), action.act_dir)
        fmag = action.act_rate_N_per_mm * (action.act_target_mm - disp)  # (B, nA)
        Fa_ = fmag[..., None] * action.act_dir
        Wa = np.concatenate([Fa_, _cross(aarm, Fa_)], axis=-1)
        onehot = np.zeros((nE + 2, len(ae)))
        onehot[ae, np.arange(len(ae))] = 1.0
        W = W + np.einsum("el,blj->bej", onehot, Wa)
        act_force = fmag

    res_body = W[:, :nE].reshape(B, 6 * nE)
    # Spring rod axial balances.
    if nR:
        Rrod = R[:, L.rod_entity]  # (B, nR, 3, 3)
        e_axis = -np.einsum("brij,rj->bri", Rrod, L.rod_axis_rel_mm) / np.linalg.norm(L.rod_axis_rel_mm, axis=1)[:, None]
        F2 = L.rod_end2_sign[:, None] * Fg[:, L.rod_end2_bushing]
        axial_N = L.rod_axial.evaluate(ua) + action.preload_factor * L.rod_preload_N
        res_axial = np.einsum("bri,bri->br", F2, e_axis) - axial_N
        res = np.concatenate([res_body, res_axial], axis=1)
    else:
        axial_N = np.zeros((B, 0))
        res = res_body
    if not details:
        return res
    # Chassis load: what the suspension puts into the chassis and the rack through its bushings,
    # about the GRS origin (the wheel pad is the rig's, not the chassis').
    W_ground = W[:, nE:].sum(axis=1)  # about each ground entity "centre" = origin / rack offset
    # rack entity centre is at the rack offset: move its moment to the origin
    W_ground[:, 3:] += _cross(centre[:, nE + 1], W[:, nE + 1, :3])
    det = dict(trans=trans, R=R, centre=centre, x=x, d=d, E=E, q=q, f_loc=f_loc, Fg=Fg, Mg=Mg, ua=ua,
               axial_N=axial_N, W_ground=W_ground, W_rack=W[:, nE + 1], act_force_N=act_force)
    return res, det


def jacobian(model, U, action: Action, h: float = COMPLEX_STEP):
    """(f, J) at state U (N,) by the complex step: one batched residual call, exact to rounding."""
    N = U.shape[0]
    Uc = U.astype(complex)[None, :] + 1j * h * np.eye(N)
    r = evaluate(model, Uc, action)
    return r[0].real.copy(), (r.imag / h).T


def residual(model, U, action: Action):
    """f(U) for one state (N,) as a real vector."""
    return evaluate(model, U[None, :], action)[0]


def tangent_stiffness(model, U=None, action: Action | None = None):
    """The Jacobian df/dU at U (default: the design position with nothing applied)."""
    U = np.zeros(model.n_unknowns) if U is None else U
    return jacobian(model, U, action or Action())[1]
