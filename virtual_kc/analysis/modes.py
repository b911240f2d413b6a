"""Natural frequencies and mode shapes about a converged equilibrium (small vibrations, no damping).

``modes(result)`` linearises the model about the state of a converged :class:`SolveResult`:

- **Stiffness.** The residual ``f(U)`` holds, per element, the force balance (N) and the moment
  balance about its current reference point (N*mm), and per spring rod its axial balance (N). The
  unknowns are the translation of the reference point (mm), the X1Z2Y3 angles (rad) and the axial
  deformation (mm). The generalised force conjugate to the unknowns is ``Q = S(U)^T f(U)`` with
  ``S = diag(I, T(angles), ..., 1)``, where ``T`` maps angle rates to the angular velocity in the
  vehicle frame. ``K = -dQ/dU`` comes from one complex-step call (exact to rounding; it includes the
  ``dS/dU f`` term, zero at an exact equilibrium). K contains the material stiffness of bushings,
  rods and stops at their current deflections and the geometric stiffness of the preloads and of
  the applied loads (dead loads: they keep their value and direction and move with the element).
- **Mass.** ``M = sum A^T diag(m I, R J R^T) A`` over the elements with an ``inertia`` block, where
  ``A`` maps the unknowns' rates to the velocity of the centre of mass and the angular velocity
  (at the equilibrium pose). A spring rod's end masses are point masses; the end-2 mass moves with
  the axial deformation.
- **Massless unknowns** (spring rods without mass, their axial deformations, bodies without an
  inertia block, the spin of a point mass) span the null space of M. They are condensed out
  statically (Guyan): ``K_red = K_mm - K_ms K_ss^-1 K_sm``. For unknowns that truly have no mass
  this is exact, not an approximation. Massless directions are found per unknown from the
  Jacobi-scaled M (eigenvalues below 1e-10 of the largest).
- **Eigenproblem.** ``K_red y = w^2 M_red y`` by ``scipy.linalg.eigh``, in consistent units
  (kg, mm, s: 1 N/mm = 1000 kg/s^2, 1 N*mm/rad = 1000 kg*mm^2/s^2). Shapes are mass-normalised
  (``phi^T M phi = 1`` with M in kg, kg*mm, kg*mm^2: translations in mm/sqrt(kg), angles in
  rad/sqrt(kg)) and expanded back to every unknown.
- **Symmetry.** K is symmetric at equilibrium for conservative elements (translational bushing
  rates, spring rods, stops, forces of fixed direction). Two things make it slightly non-symmetric:
  applied *moments* of fixed direction (not conservative for finite rotations), and the bushings'
  rotational law (moment components are functions of the X1Z2Y3 angles of the relative rotation,
  which is not the gradient of an energy once a bushing is twisted and loaded). Both are of the
  order of load times rotation. The eigenproblem uses the symmetric part ``(K + K^T)/2`` (the
  antisymmetric part changes frequencies only at second order); ``asymmetry`` reports its relative
  size and ``nonsymmetric_shift`` how far the eigenvalues of the full non-symmetric K lie from it.
- **Wheel pad.** A rig's wheel pad (displacement control) is replaced by a dead load equal to its
  force: the wheel is free, on no tyre. ``tyre_rate_N_per_mm`` puts a vertical tyre spring of that
  rate at the contact patch instead (its force held as it was), for wheel hop on a tyre.

Per mode, the kinetic energy is split per element and direction (centre-of-mass translation x, y,
z and rotation about x, y, z, vehicle frame) and the strain energy per elastic element (bushings
by local direction, spring rods, tyre); ``geometric`` is the share of the preloads and loads.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import ConfigError
from ..model.elements import DIRECTIONS
from ..model.rotations import matrix_from_angles
from ..model.equations import Action, evaluate

H = 1e-30  # complex step
N_PER_MM_TO_KG_PER_S2 = 1.0e3  # 1 N/mm = 1000 kg/s^2 (and 1 N*mm/rad = 1000 kg*mm^2/s^2)
MASSLESS_TOL = 1e-10
KE_DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")
CARRIER_MEANING = {"x": "longitudinal compliance", "y": "lateral", "z": "vertical (wheel hop)",
                   "rx": "camber", "ry": "wind-up (side view angle)", "rz": "steer (toe)"}


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Natural frequencies and mode shapes at one equilibrium; column i of ``shapes`` is mode i.

    ``frequencies_Hz`` ascending (a negative value is a divergent direction: the equilibrium is
    unstable, |f| is then the growth rate / 2 pi); ``shapes`` (N, n) mass-normalised in the model's
    unknowns (mm/sqrt(kg), rad/sqrt(kg)); ``kinetic`` (n, nE, 6) fractions of each mode's kinetic
    energy per element and direction (:data:`KE_DIRECTIONS`: centre-of-mass translation, rotation,
    vehicle frame); ``descriptions`` one text per mode. Computed on first use: ``strain`` (n,
    len(strain_labels)) fractions of the elastic strain energy per bushing direction, spring rod and
    tyre, and ``geometric`` (n,) the share of the modal stiffness that comes from preloads and loads
    (1 - elastic / total).
    """

    model: object = field(repr=False)
    result: object = field(repr=False)
    action: Action = field(repr=False)  # what the vibration happens under (see modal_action)
    frequencies_Hz: np.ndarray
    shapes: np.ndarray = field(repr=False)
    kinetic: np.ndarray = field(repr=False)
    descriptions: tuple
    stiffness: np.ndarray = field(repr=False)  # (N, N) symmetric part of K: N/mm, N/rad, N*mm/rad
    mass: np.ndarray = field(repr=False)  # (N, N) kg, kg*mm, kg*mm^2
    massless: tuple = ()  # the unknowns (and point-mass directions) condensed out
    asymmetry: float = 0.0  # |K - K^T| / |K + K^T| (Frobenius, diagonally scaled)
    nonsymmetric_shift: float = 0.0  # max relative change of w^2 with the full non-symmetric K
    tyre_rate_N_per_mm: float | None = None
    compute_ms: float = 0.0

    @property
    def n_modes(self) -> int:
        return len(self.frequencies_Hz)

    def dominant(self, i: int, n: int = 3, share: float = 0.7):
        """[(element, direction, fraction)] of mode i's kinetic energy, largest first, until ``share``."""
        k = self.kinetic[i]
        order = np.argsort(-k, axis=None)
        out, tot = [], 0.0
        for flat in order[:n]:
            e, d = divmod(int(flat), 6)
            out.append((self.model.entities[e].name, KE_DIRECTIONS[d], float(k[e, d])))
            tot += k[e, d]
            if tot >= share:
                break
        return out

    def carrier_modes_Hz(self, keys: str = "meaning") -> dict:
        """Per direction of the wheel carrier, the frequency of the mode with the largest kinetic
        energy share in that direction (the modes tracked along a sequence), keyed by its meaning
        (CARRIER_MEANING: "longitudinal compliance", ...) or by ``keys="direction"`` ("x", ...)."""
        e = self.model.entity_index(self.model.wheel.carrier)
        out = {}
        for j, d in enumerate(KE_DIRECTIONS):
            i = int(np.argmax(self.kinetic[:, e, j]))
            out[CARRIER_MEANING[d] if keys == "meaning" else d] = float(self.frequencies_Hz[i])
        return out

    @cached_property
    def _strain(self):
        return _strain_energies(self.model, self.result.x, self.action, self.shapes, self.stiffness)

    @property
    def strain(self) -> np.ndarray:
        return self._strain[0]

    @property
    def strain_labels(self) -> tuple:
        return self._strain[1]

    @property
    def geometric(self) -> np.ndarray:
        return self._strain[2]

    def to_dict(self, n: int | None = None) -> dict:
        """JSON-ready summary of the first ``n`` modes (all by default); fractions below 0.05 % left out."""
        names = [e.name for e in self.model.entities]
        modes = []
        for i in range(self.n_modes if n is None else min(n, self.n_modes)):
            ke = {names[e]: {d: float(self.kinetic[i, e, j]) for j, d in enumerate(KE_DIRECTIONS)
                             if self.kinetic[i, e, j] >= 5e-4}
                  for e in range(len(names)) if self.kinetic[i, e].sum() >= 5e-4}
            se = {lab: float(v) for lab, v in zip(self.strain_labels, self.strain[i]) if v >= 5e-4}
            modes.append({"mode": i + 1, "frequency_Hz": float(self.frequencies_Hz[i]),
                          "description": self.descriptions[i], "kinetic_energy_fraction": ke,
                          "strain_energy_fraction": se, "geometric_stiffness_fraction": float(self.geometric[i])})
        return {"n_modes": self.n_modes, "frequencies_Hz": [float(f) for f in self.frequencies_Hz],
                "massless_condensed": list(self.massless), "asymmetry": self.asymmetry,
                "nonsymmetric_shift": self.nonsymmetric_shift, "tyre_rate_N_per_mm": self.tyre_rate_N_per_mm,
                "compute_ms": self.compute_ms, "modes": modes}


MODE_CHANNELS = ("mode_1_Hz", "mode_vertical_Hz", "mode_longitudinal_Hz", "mode_lateral_Hz", "mode_camber_Hz",
                 "mode_wind_up_Hz", "mode_steer_Hz")
"""Per-step channels of ``virtual-kc run --modes``: the lowest frequency, then per direction of the
wheel carrier (z, x, y, rx, ry, rz) the frequency of the mode with the most kinetic energy in it."""
_CHANNEL_DIRECTION = {"mode_vertical_Hz": "z", "mode_longitudinal_Hz": "x", "mode_lateral_Hz": "y",
                      "mode_camber_Hz": "rx", "mode_wind_up_Hz": "ry", "mode_steer_Hz": "rz"}


def mode_channels(result) -> dict:
    """The :data:`MODE_CHANNELS` of a converged result (Hz); NaN for None (a failed step)."""
    if result is None:
        return {k: float("nan") for k in MODE_CHANNELS}
    mr = modes(result)
    ch = {"mode_1_Hz": float(mr.frequencies_Hz[0])}
    by_dir = mr.carrier_modes_Hz(keys="direction")
    for k, d in _CHANNEL_DIRECTION.items():
        ch[k] = by_dir[d]
    return ch


# ------------------------------------------------------------------------------------------------
def rate_matrix(ang) -> np.ndarray:
    """T (3, 3) with omega = T @ d(angles)/dt (vehicle frame), for X1Z2Y3 angles (about x, y, z), rad.

    R = rotx(a) rotz(c) roty(b), so omega = a' e_x + b' rotx(a) rotz(c) e_y + c' rotx(a) e_z.
    Accepts complex angles (the complex step differentiates through it).
    """
    a, c = ang[0], ang[2]
    ca, sa, cc, sc = np.cos(a), np.sin(a), np.cos(c), np.sin(c)
    T = np.zeros((3, 3), dtype=np.result_type(ang, float))
    T[0, 0] = 1.0
    T[:, 1] = (-sc, ca * cc, sa * cc)
    T[:, 2] = (0.0, -sa, ca)
    return T


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def has_masses(model) -> bool:
    return any(e.inertia is not None and e.inertia.total_mass_kg > 0 for e in model.entities)


def require_masses(model):
    if not has_masses(model):
        raise ConfigError(model.file, None, f"bodies.{model.wheel.carrier}.inertia",
                          "a model without masses (no body or spring rod has an inertia block)",
                          "at least one element with mass for a modal analysis, e.g. "
                          f"bodies: {{{model.wheel.carrier}: {{inertia: {{mass_kg: 25, centre_of_mass: "
                          f"{model.wheel.centre}, inertia_kgmm2: {{xx: 1.2e6, yy: 2.0e6, zz: 1.2e6}}}}}}}} "
                          "(see docs/modes.md)")


def modal_action(result, tyre_rate_N_per_mm: float | None = None) -> Action:
    """The action the vibration happens under: the loads held as dead loads, the wheel pad's force
    held as a dead load (or, with a tyre rate, a vertical tyre spring carrying the same force)."""
    model, a = result.model, result.action
    det = result.details
    L = model.layout
    ent, rel, F, Mo = list(a.load_entity), list(a.load_rel_mm), list(a.load_force_N), list(a.load_moment_Nmm)
    pad_force = {}  # carrier entity -> the pad force a tyre spring takes over
    carriers = [L.entity_index[w.carrier] for w in model.wheels]
    for j, (e, r, n) in enumerate(zip(a.act_entity, a.act_rel_mm, a.act_dir)):
        f = float(det["act_force_N"][0, j])
        if tyre_rate_N_per_mm is not None and int(e) in carriers and int(e) not in pad_force:
            pad_force[int(e)] = f
            continue
        ent.append(e)
        rel.append(r)
        F.append(f * np.asarray(n, float))
        Mo.append(np.zeros(3))
    kw = {}
    if tyre_rate_N_per_mm is not None:
        if not tyre_rate_N_per_mm > 0:
            raise ValueError(f"tyre_rate_N_per_mm must be positive, got {tyre_rate_N_per_mm!r}")
        es, rs, targets = [], [], []
        for w in model.wheels:  # a tyre under every wheel (an axle's too)
            e = L.entity_index[w.carrier]
            r = model.hardpoints[w.contact_patch] - L.ref_mm[e]
            p = det["centre"][0, e] + det["R"][0, e] @ r
            disp = float(p[2] - (L.ref_mm[e] + r)[2])
            es.append(e)
            rs.append(r)
            targets.append(disp + pad_force.get(e, 0.0) / float(tyre_rate_N_per_mm))
        k = len(es)
        kw = dict(act_entity=np.array(es), act_rel_mm=np.array(rs), act_dir=np.tile([0.0, 0.0, 1.0], (k, 1)),
                  act_rate_N_per_mm=np.full(k, float(tyre_rate_N_per_mm)), act_target_mm=np.array(targets))
    return Action(np.array(ent, int), np.array(rel, float).reshape(-1, 3), np.array(F, float).reshape(-1, 3),
                  np.array(Mo, float).reshape(-1, 3), a.rack_mm, a.preload_factor, **kw)


def generalised_stiffness(model, x, action: Action) -> np.ndarray:
    """K = -dQ/dU (N, N) at state x, with Q = S^T f the generalised force conjugate to the unknowns
    (N per mm, N*mm per rad). The exact Jacobian of f (complex step, compiled when numba is there)
    plus the ``dS/dU f`` term (zero at an exact equilibrium)."""
    from ..solver import kernel
    from ..model.equations import jacobian

    jac = kernel.jacobian if kernel.AVAILABLE else jacobian
    f, J = jac(model, np.ascontiguousarray(x, dtype=float), action)
    K = -J.copy()
    I3 = np.eye(3)
    for e in range(model.layout.n_entities):
        r = slice(6 * e + 3, 6 * e + 6)
        ang = x[r]
        T = rate_matrix(ang)
        K[r] = -(T.T @ J[r])
        dT = _rate_matrices(ang.astype(complex)[None, :] + 1j * H * I3).imag / H  # (k, 3, 3): dT/d ang_k
        K[r, r] -= np.einsum("kji,j->ik", dT, f[r])
    return K


def deflection_derivatives(model, x, action: Action, directions):
    """(dq, dp): derivatives of the bushing deflections (nBu*6, n; mm and deg) and of the actuators'
    displacement (nA, n; mm) along the columns of ``directions`` (N, n). One complex-step call."""
    n = directions.shape[1]
    Uc = x.astype(complex)[None, :] + 1j * H * directions.T
    det = evaluate(model, Uc, action, details=True)[1]
    dq = (det["q"].imag / H).reshape(n, -1).T
    dp = None
    if len(action.act_entity):
        ae = action.act_entity
        aarm = np.einsum("blij,lj->bli", det["R"][:, ae], action.act_rel_mm)
        pos = np.einsum("bli,li->bl", det["centre"][:, ae] + aarm, action.act_dir)
        dp = (pos.imag / H).T
    return dq, dp


def _rate_matrices(ang):
    a, c = ang[:, 0], ang[:, 2]
    ca, sa, cc, sc = np.cos(a), np.sin(a), np.cos(c), np.sin(c)
    T = np.zeros((ang.shape[0], 3, 3), dtype=ang.dtype)
    T[:, 0, 0] = 1.0
    T[:, 0, 1], T[:, 1, 1], T[:, 2, 1] = -sc, ca * cc, sa * cc
    T[:, 1, 2], T[:, 2, 2] = -sa, ca
    return T


def _velocity_maps(model, x):
    """Per element with mass: (entity index, columns, [(mass kg, A_v (3, nc))], A_w (3, nc), J_grs (3, 3)).

    ``A_v`` maps the element's unknown rates to a point mass's velocity (mm/s), ``A_w`` to the
    angular velocity (rad/s); J_grs is the inertia tensor about the centre of mass at the current pose."""
    L = model.layout
    nE = L.n_entities
    rods = {s.name: (k, s) for k, s in enumerate(model.spring_rods)}
    out = []
    for e, ent in enumerate(model.entities):
        mp = ent.inertia
        if mp is None or mp.total_mass_kg <= 0:
            continue
        ang = x[6 * e + 3: 6 * e + 6]
        R = matrix_from_angles(ang)
        T = rate_matrix(ang)
        cols = list(range(6 * e, 6 * e + 6))
        rod = rods.get(ent.name)
        if rod is not None:
            cols.append(6 * nE + rod[0])
        nc = len(cols)
        A_w = np.zeros((3, nc))
        A_w[:, 3:6] = T
        points = []

        def point_map(r_design):
            r = R @ r_design
            A = np.zeros((3, nc))
            A[:, :3] = np.eye(3)
            A[:, 3:6] = -_skew(r) @ T
            return A

        J = np.zeros((3, 3))
        if mp.mass_kg > 0:
            points.append((mp.mass_kg, point_map(mp.centre_of_mass_mm - L.ref_mm[e])))
            J = R @ mp.inertia_kgmm2 @ R.T
        if rod is not None:
            k, s = rod
            m1, m2 = mp.end_masses_kg
            if m1 > 0:
                points.append((m1, point_map(model.hardpoints[s.ends[0]] - L.ref_mm[e])))
            if m2 > 0:
                rel2 = model.hardpoints[s.ends[1]] - L.ref_mm[e]
                ua = x[6 * nE + k]
                A = point_map((1.0 - ua / s.length_mm) * rel2)
                A[:, 6] = -(R @ rel2) / s.length_mm
                points.append((m2, A))
        out.append((e, cols, points, A_w, J))
    return out


def mass_matrix(model, x, maps=None) -> np.ndarray:
    """M (N, N) in the model's unknowns at state x: kg (translations), kg*mm, kg*mm^2 (angles, rad)."""
    N = x.shape[0]
    M = np.zeros((N, N))
    for e, cols, points, A_w, J in (maps if maps is not None else _velocity_maps(model, x)):
        Mb = A_w.T @ J @ A_w
        for m, A in points:
            Mb += m * (A.T @ A)
        M[np.ix_(cols, cols)] += Mb
    return M


def _master_basis(M, maps):
    """(T_r, T_n, lam_r, light): bases of the massive and massless subspaces of M, found per element
    (M is block-diagonal by element) from the Jacobi-scaled block; ``light`` are the unknowns that
    carry no mass at all. Columns of T_r are M-orthogonal with T_r^T M T_r = diag(lam_r)."""
    N = M.shape[0]
    r_cols, n_cols, lam_r = [], [], []
    covered = np.zeros(N, bool)
    for e, cols, *_ in maps:
        cols = np.asarray(cols)
        covered[cols] = True
        B = M[np.ix_(cols, cols)]
        d = np.diag(B).copy()
        heavy = d > 0
        s = np.zeros(len(cols))
        s[heavy] = 1.0 / np.sqrt(d[heavy])
        lam, V = np.linalg.eigh(B * s[:, None] * s[None, :])
        keep = lam > MASSLESS_TOL * lam.max()
        for j in range(len(lam)):
            col = np.zeros(N)
            col[cols] = s * V[:, j] if keep[j] else np.where(heavy, s, 1.0) * V[:, j]
            (r_cols if keep[j] else n_cols).append(col)
            if keep[j]:
                lam_r.append(lam[j])
    light = np.flatnonzero(~covered)
    for i in light:
        col = np.zeros(N)
        col[i] = 1.0
        n_cols.append(col)
    T_r = np.array(r_cols).T.reshape(N, -1)
    T_n = np.array(n_cols).T.reshape(N, -1)
    return T_r, T_n, np.array(lam_r), light


def _condense(K, T_r, T_n):
    """(K_red, G) of the static (Guyan) condensation: massless coordinates z = -G y."""
    Krr = T_r.T @ K @ T_r
    if T_n.shape[1] == 0:
        return Krr, None
    KT_n = K @ T_n
    G = np.linalg.solve(T_n.T @ KT_n, T_n.T @ K @ T_r)
    return Krr - (T_r.T @ KT_n) @ G, G


def modes(result, tyre_rate_N_per_mm: float | None = None, n_modes: int | None = None) -> ModalResult:
    """Natural frequencies (Hz) and mass-normalised mode shapes about the equilibrium of a converged
    :class:`~virtual_kc.analysis.result.SolveResult` (see the module docstring for the method).

    ``tyre_rate_N_per_mm``: a vertical tyre spring at the contact patch (default: none, the wheel
    hangs free; a rig's wheel pad becomes a dead load). ``n_modes``: keep only the lowest ones.
    Raises :class:`~virtual_kc.errors.ConfigError` when the model has no masses and ValueError for
    a result that did not converge.
    """
    from scipy.linalg import eigh

    t0 = time.perf_counter()
    model = result.model
    require_masses(model)
    if not result.converged:
        raise ValueError(f"modes need a converged equilibrium; this result {result.message}")
    x = result.x
    action = modal_action(result, tyre_rate_N_per_mm)
    K = generalised_stiffness(model, x, action)
    maps = _velocity_maps(model, x)
    M = mass_matrix(model, x, maps)
    Ks = 0.5 * (K + K.T)
    dg = np.sqrt(np.abs(np.diag(Ks)))
    dg[dg == 0] = 1.0
    scale = 1.0 / dg[:, None] / dg[None, :]
    asym = float(np.linalg.norm((K - K.T) * scale) / np.linalg.norm((K + K.T) * scale))

    T_r, T_n, lam_r, light = _master_basis(M, maps)
    try:
        Kred, G = _condense(Ks, T_r, T_n)
    except np.linalg.LinAlgError:
        raise ValueError("the massless unknowns cannot be condensed: their stiffness matrix is singular (a "
                         "massless mechanism); give those elements mass or stiffness") from None
    # M_red = diag(lam_r): the standard symmetric problem in y' = sqrt(lam) y (LAPACK's generalised
    # driver gains nothing here and is slow under thread contention on a busy machine)
    sq = 1.0 / np.sqrt(lam_r)
    w2, Yt = eigh(N_PER_MM_TO_KG_PER_S2 * Kred * sq[:, None] * sq[None, :], driver="evd")
    Y = sq[:, None] * Yt
    shift = 0.0
    if asym > 1e-12:  # the eigenvalues of the full, non-symmetric K, for the record
        ev = np.sort(np.linalg.eigvals(N_PER_MM_TO_KG_PER_S2 * _condense(K, T_r, T_n)[0] / lam_r[:, None]).real)
        shift = float(np.max(np.abs(ev - w2) / np.maximum(np.abs(w2), 1e-300)))
    if n_modes is not None:
        w2, Y = w2[:n_modes], Y[:, :n_modes]
    Phi = T_r @ Y if G is None else T_r @ Y - T_n @ (G @ Y)
    freq = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)

    n = len(w2)
    kin = np.zeros((n, model.layout.n_entities, 6))
    for e, cols, points, A_w, J in maps:
        ph = Phi[cols]  # (nc, n)
        w = A_w @ ph
        kin[:, e, 3:] = (w * (J @ w)).T
        for m, A in points:
            v = A @ ph
            kin[:, e, :3] += m * (v * v).T
    tot = kin.sum(axis=(1, 2))
    kin /= np.where(tot > 0, tot, 1.0)[:, None, None]

    massless = tuple(model.layout.unknown_labels[i] for i in light)
    n_point = T_n.shape[1] - len(light)  # e.g. the spin of a rod with only end masses
    if n_point:
        massless += (f"{n_point} direction(s) of point masses without rotary inertia",)
    mr = ModalResult(model, result, action, freq, Phi, kin, (), Ks, M, massless, asym, shift, tyre_rate_N_per_mm)
    object.__setattr__(mr, "descriptions", tuple(describe(mr, i) for i in range(n)))
    object.__setattr__(mr, "compute_ms", 1e3 * (time.perf_counter() - t0))
    return mr


def _strain_energies(model, x, action, Phi, Ks):
    """(fractions (n, nEl), labels, geometric (n,)): each mode's elastic strain energy per bushing
    direction, spring rod and tyre, as fractions of their sum; geometric = 1 - sum / (phi^T K phi / 2)."""
    L = model.layout
    nBu = len(model.bushings)
    dq, dp = deflection_derivatives(model, x, action, Phi)
    q = evaluate(model, x[None, :], action, details=True)[1]["q"][0].reshape(-1)
    rates = (L.bushing_curves.evaluate(q.astype(complex)[None, :] + 1j * H).imag / H)[0]  # N/mm, N*mm/deg
    rates = rates * np.tile([1.0, 1.0, 1.0, np.pi / 180, np.pi / 180, np.pi / 180], nBu)  # 0.5 k dq^2 in N*mm
    cols = [0.5 * rates[:, None] * dq ** 2]
    labels = [f"{b.name} {d}" for b in model.bushings for d in DIRECTIONS]
    if L.n_rods:
        ua = x[6 * L.n_entities:]
        kr = (L.rod_axial.evaluate(ua.astype(complex)[None, :] + 1j * H).imag / H)[0]
        cols.append(0.5 * kr[:, None] * Phi[6 * L.n_entities:] ** 2)
        labels += [f"{s.name} axial" for s in model.spring_rods]
    if dp is not None:
        cols.append(0.5 * action.act_rate_N_per_mm[:, None] * dp ** 2)
        labels += ["tyre"] * len(action.act_entity)
    E = np.concatenate(cols, axis=0).T
    elastic = E.sum(axis=1)
    total = 0.5 * np.einsum("in,ij,jn->n", Phi, Ks, Phi)
    geometric = 1.0 - elastic / np.where(total != 0, total, 1.0)
    return E / np.where(elastic > 0, elastic, 1.0)[:, None], tuple(labels), geometric


def describe(mr: ModalResult, i: int) -> str:
    """e.g. ``"upright x 78 %: longitudinal compliance"`` (then the next largest shares)."""
    parts = mr.dominant(i)
    e, d, frac = parts[0]
    text = f"{e} {d} {100 * frac:.0f} %"
    meaning = CARRIER_MEANING.get(d) if e in {w.carrier for w in mr.model.wheels} else None
    if meaning:
        text += f": {meaning}"
    rest = ", ".join(f"{e2} {d2} {100 * f2:.0f} %" for e2, d2, f2 in parts[1:] if f2 >= 0.05)
    return text + (f" (with {rest})" if rest else "")


@dataclass(frozen=True)
class ModeMotion:
    """The linearised motion of mode i for drawing: at time fraction t the hardpoints are
    ``equilibrium + amplitude * sin(2 pi t) * rate`` and the wheel turns by ``amplitude * sin(2 pi t) *
    wheel_spin`` (rad, vehicle frame) about its centre. ``rate`` (mm per unit of the mass-normalised
    shape) comes from the complex step through the model's kinematics; ``amplitude`` makes the
    largest hardpoint motion ``target_fraction`` of the suspension's size."""

    equilibrium: dict
    rate: dict
    wheel_centre: np.ndarray
    wheel_centre_rate: np.ndarray
    wheel_rotation: np.ndarray
    wheel_spin: np.ndarray
    amplitude: float

    def at(self, s: float):
        """(hardpoints dict, wheel centre, wheel rotation) at ``amplitude * s`` (s in [-1, 1])."""
        a = self.amplitude * s
        hp = {k: v + a * self.rate[k] for k, v in self.equilibrium.items()}
        return hp, self.wheel_centre + a * self.wheel_centre_rate, rotation_of_vector(a * self.wheel_spin) @ self.wheel_rotation


def mode_motion(mr, i: int, target_fraction: float = 0.05) -> ModeMotion:
    r = mr.result
    h = 1e-30
    rc = dataclasses.replace(r, x=r.x + 1j * h * mr.shapes[:, i], tangent=None)
    eq = {k: np.asarray(v, float) for k, v in r.hardpoints_mm.items()}
    rate = {k: np.asarray(v).imag / h for k, v in rc.hardpoints_mm.items()}
    Rc = np.asarray(rc.wheel_rotation)
    W = (Rc.imag / h) @ Rc.real.T
    spin = np.array([W[2, 1], W[0, 2], W[1, 0]])
    P = np.array(list(eq.values()))
    size = float((P.max(0) - P.min(0)).max()) or 1.0
    d = max(float(np.linalg.norm(v)) for v in rate.values())
    return ModeMotion(eq, rate, np.asarray(r.wheel_centre_mm, float), np.asarray(rc.wheel_centre_mm).imag / h,
                      np.asarray(r.wheel_rotation, float), spin, target_fraction * size / d if d > 0 else 0.0)


def rotation_of_vector(w):
    """The rotation matrix of the rotation vector ``w`` (rad; Rodrigues)."""
    th = float(np.linalg.norm(w))
    if th < 1e-15:
        return np.eye(3)
    k = w / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * (K @ K)
