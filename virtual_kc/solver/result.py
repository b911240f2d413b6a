"""What a solve returns: the state plus everything a K&C rig reports, in config units.

Sign conventions of the wheel channels (checked against the paper's Tables 6 and 7 for its left
wheel, and mirrored so that they mean the same on a right wheel):

- ``dX_mm``, ``dY_mm``, ``dZ_mm``: wheel-centre displacement in the vehicle frame (X forward,
  Y left, Z up). ``dTrack_mm`` is the outward lateral displacement (``side_sign * dY``) and
  ``dWheelbase_mm`` equals ``dX_mm``.
- ``dCamber_deg``: positive top outward. Left wheel: ``-rx``; right wheel: ``+rx``.
- ``dToe_deg``: positive toe-in (front of the wheel inward). Left: ``-rz``; right: ``+rz``.
- ``dSWA_deg`` (side view angle): positive top rearward, ``-ry`` on both sides.

``rx, ry, rz`` are the X1Z2Y3 rotation angles of the wheel carrier (paper Eq. 27).

A wheel that declares its spin axis (``static_camber_deg`` / ``static_toe_deg`` or ``spin_axis``,
:mod:`virtual_kc.model.wheel_axes`) reads its angles from that axis instead, exactly as ISO 8855
defines them: with ``A = R W0`` the wheel frame and ``(phi, theta, psi)`` its Z1X2Y3 angles,
``camber_deg = -side_sign * phi`` (the wheel plane's true inclination), ``toe_deg = -side_sign * psi``
(the spin axis' angle in the top view), ``dCamber_deg`` and ``dToe_deg`` their changes from the
static values, and ``dSWA_deg = -theta`` (the rotation about the spin axis). Such a wheel also
reports the absolute ``camber_deg`` and ``toe_deg``.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..model.elements import DIRECTIONS
from ..model.rotations import angles_from_matrix, cross3
from ..model.wheel_axes import frame_angles
from . import details_kernel as _details_kernel
from .friction import deflections as friction_deflections
from ..model.equations import Action, evaluate, jacobian

WHEEL_CHANNELS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")


@dataclass(frozen=True)
class BushingState:
    """One bushing after a solve.

    ``deformation_local``: (x, y, z in mm, rx, ry, rz in deg) of side B relative to side A in the
    bushing frame. ``force_local_N`` / ``moment_local_Nmm``: the reaction the bushing exerts on side A,
    in the bushing frame (side B receives the opposite). ``rotation``: the bushing frame in the GRS
    (columns are the local axes). ``force_global_N`` / ``moment_global_Nmm`` in the GRS.
    """

    name: str
    position_mm: np.ndarray
    rotation: np.ndarray
    deformation_local: np.ndarray
    force_local_N: np.ndarray
    moment_local_Nmm: np.ndarray
    force_global_N: np.ndarray
    moment_global_Nmm: np.ndarray


@dataclass(frozen=True)
class SpringRodState:
    """``axial_force_N`` positive in compression; ``axial_deformation_mm`` positive in compression."""

    name: str
    axial_force_N: float
    axial_deformation_mm: float
    end1_mm: np.ndarray
    end2_mm: np.ndarray


@dataclass(frozen=True)
class WheelState:
    """One wheel after a solve: deformed wheel centre and contact patch (mm, vehicle frame), the
    wheel's orientation ``rotation`` (columns = the wheel frame's heading, spin axis turned to +Y and
    up, in the vehicle frame: the carrier's rotation times the wheel's design frame, so the
    carrier's own axes when the wheel declares no spin axis) and the carrier's X1Z2Y3 angles (rad)."""

    name: str
    side: str
    centre_mm: np.ndarray
    contact_patch_mm: np.ndarray
    rotation: np.ndarray
    angles_rad: np.ndarray


def exact_jacobian(model, U, action) -> np.ndarray:
    """df/dU at ``U`` by the complex step (the compiled kernel when numba is there)."""
    from . import kernel  # numba: compiled on first use
    jac = kernel.jacobian if kernel.AVAILABLE else jacobian
    return jac(model, np.asarray(U, float), action)[1]


#: A steering system's channels of every step (docs/steering.md), besides ``rack_force_N``
STEERING_CHANNELS = ("steering.wheel_angle_deg", "steering.wheel_torque_Nm", "steering.torsion_bar_twist_deg",
                     "steering.column_twist_deg", "steering.rack_travel_mm", "steering.rack_travel_rel_mm",
                     "steering.housing_travel_mm")

_HARDPOINT_LAYOUTS = weakref.WeakKeyDictionary()


def _hardpoint_layout(m) -> tuple:
    """(per entity of model ``m``: (entity index, its ``"body/point"`` keys, its design points
    relative to its reference point (mm, rows), and for a spring rod the row of its end 2, the
    rod's index and length, else -1, -1, 1.0); {``"body/point"``: (entity index, row)}), cached
    per model."""
    try:
        return _HARDPOINT_LAYOUTS[m]
    except KeyError:
        pass
    rods = {s.name: (k, s) for k, s in enumerate(m.spring_rods)}
    out = []
    for e, ent in enumerate(m.entities):
        P = np.array([m.hardpoints[p] for p in ent.points]) - m.layout.ref_mm[e]
        P.setflags(write=False)
        j, k, length = -1, -1, 1.0
        if ent.name in rods:
            k, rod = rods[ent.name]
            j, length = ent.points.index(rod.ends[1]), rod.length_mm
        out.append((e, tuple(f"{ent.name}/{p}" for p in ent.points), P, j, k, length))
    rows = {key: (e, i) for e, keys, *_ in out for i, key in enumerate(keys)}
    _HARDPOINT_LAYOUTS[m] = out = (tuple(out), rows)
    return out


def wheel_angles_deg(wheel, frame) -> tuple:
    """(camber, side view angle change, toe) in deg of a wheel with a declared spin axis whose wheel
    frame (``WheelState.rotation``, :mod:`virtual_kc.model.wheel_axes`) is ``frame``: camber
    positive top outward, toe positive toe-in (absolute, ISO 8855), the side view angle change
    positive top rearward."""
    phi, theta, psi = frame_angles(frame)
    s = wheel.side_sign
    return -s * math.degrees(phi), -math.degrees(theta), -s * math.degrees(psi)


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """The solved state of :func:`virtual_kc.solver.solve`, like scipy's OptimizeResult: it tells the truth.

    What the solver knows of a state: its unknowns, poses, element forces, reactions and the
    channels read off them (:attr:`kc_channels`); the geometry metrics, which need the tangent
    and a few linear solves, are :class:`virtual_kc.analysis.result.SolveResult`'s (what
    :func:`virtual_kc.solve` returns).

    ``converged``, ``message``, ``iterations`` (Newton iterations, all load steps), ``substeps``
    (accepted load steps), ``residual_N`` / ``residual_Nmm`` (max |f| of the force and the moment
    balances), ``load_fraction`` (1.0 when converged; how far it got otherwise), ``solve_ms``.

    When not converged, the state (``x``, channels, forces) is the last converged one, at
    ``load_fraction`` of the load, while ``residual_N``, ``residual_Nmm``, ``residual_vector`` and
    :meth:`dominant_equations` describe the load step that failed: what could not be balanced.
    """

    model: object
    load: object
    action: Action
    x: np.ndarray
    converged: bool
    message: str
    iterations: int
    substeps: int
    residual_N: float
    residual_Nmm: float
    residual_vector: np.ndarray
    tol_N: float
    tol_Nmm: float
    load_fraction: float
    solve_ms: float
    tangent: object = field(default=None, repr=False)  # the solver's last Jacobian and its LU factors
    # the friction state the solve started from (virtual_kc.solver.friction.FrictionState; None for a
    # model without friction elements): ``model`` is its ``effective`` model
    friction_start: object = field(default=None, repr=False)

    @cached_property
    def friction(self):
        """The friction state after this step (None without friction elements): the start's state
        committed at this state's deflections when the step converged (return mapping), else the
        start's state unchanged (:mod:`virtual_kc.solver.friction`)."""
        st = self.friction_start
        if st is None or not self.converged:
            return st
        return st.committed(friction_deflections(st.layout, self.x, self.details["q"][0]))

    # ------------------------------------------------------------------------------------------
    @cached_property
    def details(self):
        """Poses, bushing deflections and wrenches, rod forces and chassis loads of this state
        (the ``details`` of :func:`.residual.evaluate`), compiled when numba is installed
        (:mod:`.details_kernel`, the same entries to rounding), else by the numpy reference."""
        if _details_kernel.AVAILABLE and np.isrealobj(self.x):
            return _details_kernel.details(self.model, self.x, self.action)
        return evaluate(self.model, self.x[None, :], self.action, details=True)[1]

    def dominant_equations(self, n: int = 3):
        """The ``n`` equations with the largest residual, as (label, value) pairs."""
        lab = self.model.layout.equation_labels
        order = np.argsort(-np.abs(self.residual_vector))[:n]
        return [(lab[i], float(self.residual_vector[i])) for i in order]

    # -- poses -------------------------------------------------------------------------------------
    def body_pose(self, name: str):
        """(translation of the reference point in mm, rotation matrix, X1Z2Y3 angles in rad)."""
        e = self.model.entity_index(name)
        return (self.x[6 * e: 6 * e + 3].copy(), self.details["R"][0, e].copy(), self.x[6 * e + 3: 6 * e + 6].copy())

    @cached_property
    def hardpoints_mm(self) -> dict:
        """Deformed hardpoints keyed ``"body/point"`` (a point shared by two bodies appears twice)."""
        out = {}
        for e, keys, *_ in _hardpoint_layout(self.model)[0]:
            out.update(zip(keys, self._entity_points(e)))
        return out

    @cached_property
    def _deformed_points(self) -> dict:
        """{entity index: its deformed points (n, 3) mm}, filled as they are asked for."""
        return {}

    def _entity_points(self, e: int) -> np.ndarray:
        """The deformed points of entity ``e`` in the order of its ``points`` (mm, vehicle frame)."""
        X = self._deformed_points.get(e)
        if X is None:
            _, _, P, j, k, length = _hardpoint_layout(self.model)[0][e]
            det = self.details
            X = P @ det["R"][0, e].T
            if k >= 0:  # a spring rod: its end 2 moves along the rod by its deformation
                X[j] *= 1.0 - det["ua"][0, k] / length
            X += det["centre"][0, e]
            self._deformed_points[e] = X
        return X

    def hardpoint_mm(self, key: str) -> np.ndarray:
        """One deformed hardpoint ``"body/point"`` of :attr:`hardpoints_mm` (mm), computing only
        its body's points."""
        e, i = _hardpoint_layout(self.model)[1][key]
        return self._entity_points(e)[i]

    # -- wheels -----------------------------------------------------------------------------------
    @cached_property
    def wheel_states(self) -> dict:
        """Every wheel's deformed state, by wheel name (model order): :class:`WheelState`."""
        m = self.model
        hp = self.hardpoint_mm
        out = {}
        R_all = self.details["R"][0]
        for w in m.wheels:
            R = R_all[m.entity_index(w.carrier)].copy()  # body_pose's rotation, without its two other copies
            A = R if w.spin_axis is None else R @ w.design_frame  # the wheel frame
            out[w.name] = WheelState(w.name, w.side, hp(f"{w.carrier}/{w.centre}"), hp(f"{w.carrier}/{w.contact_patch}"),
                                     A, angles_from_matrix(R))
        return out

    @cached_property
    def wheel_centre_mm(self) -> np.ndarray:
        """The deformed wheel centre of the (first) wheel, mm."""
        return self.wheel_states[self.model.wheel.name].centre_mm

    @cached_property
    def contact_patch_mm(self) -> np.ndarray:
        return self.wheel_states[self.model.wheel.name].contact_patch_mm

    @cached_property
    def wheel_rotation(self) -> np.ndarray:
        return self.wheel_states[self.model.wheel.name].rotation

    @cached_property
    def wheel_angles_rad(self) -> np.ndarray:
        """X1Z2Y3 angles (rx, ry, rz) of the (first) wheel carrier, rad."""
        return self.wheel_states[self.model.wheel.name].angles_rad

    @cached_property
    def kc_channels(self) -> dict:
        """``SolveResult.channels`` without the geometry metrics (what a study that fits no geometry
        channel needs: the metrics cost an exact Jacobian and a few solves per state)."""
        head, tail = self._kc_channels
        return {**head, **tail}

    @cached_property
    def _kc_channels(self) -> tuple:
        """(the channels before the geometry metrics, the channels after them)."""
        m = self.model
        det = self.details
        ch = {}
        pads = {}
        if det["act_force_N"] is not None:
            from .loads import pad_targets
            pads = {w.name: j for j, (w, _) in enumerate(pad_targets(m, self.load))}
        for w in m.wheels:
            st = self.wheel_states[w.name]
            s = w.side_sign
            p = m.channel_prefix(w)
            d = st.centre_mm - m.hardpoints[w.centre]
            if w.spin_axis is None:  # the carrier's Y axis: the paper's X1Z2Y3 carrier angles (Eq. 27)
                rx, ry, rz = np.rad2deg(st.angles_rad)
                dcamber, dswa, dtoe = float(-s * rx), float(-ry), float(-s * rz)
                absolute = {}
            else:  # the declared spin axis (module docstring): ISO camber and toe, exact
                camber, dswa, toe = wheel_angles_deg(w, st.rotation)
                camber0, toe0 = w.static_angles_deg
                dcamber, dtoe = camber - camber0, toe - toe0
                absolute = {p + "camber_deg": camber, p + "toe_deg": toe}
            ch.update({
                p + "dX_mm": float(d[0]), p + "dY_mm": float(d[1]), p + "dZ_mm": float(d[2]),
                p + "dCamber_deg": dcamber, p + "dSWA_deg": dswa, p + "dToe_deg": dtoe,
                p + "dTrack_mm": float(s * d[1]), p + "dWheelbase_mm": float(d[0]), **absolute,
            })
        for rod in self.spring_rods.values():
            ch[f"{rod.name}.force_N"] = rod.axial_force_N
            ch[f"{rod.name}.deformation_mm"] = rod.axial_deformation_mm
        for w in m.wheels:
            if w.name in pads:
                ch[m.channel_prefix(w) + "pad_force_N"] = float(det["act_force_N"][0, pads[w.name]])
        ch["rack_force_N"] = float(det["W_rack"][0, :3] @ m.rack_axis)
        tail = dict(self._roll_channels(pads))
        if m.steering is not None:
            steering = self._steering_channels()
            ch["rack_force_N"] = steering.pop("rack_force_N")
            tail.update(steering)
        if m.anti_roll_bars:
            idx = self._bushing_index
            for bar in m.anti_roll_bars:
                k = idx[bar.torsion_bushing]
                tail[f"{bar.name}.twist_deg"] = float(det["q"][0, k, bar.twist_direction])
                tail[f"{bar.name}.torque_Nm"] = float(det["f_loc"][0, k, bar.twist_direction]) / 1000.0
        return ch, tail

    @cached_property
    def exact_tangent(self) -> np.ndarray:
        """df/dU at this state by the complex step (the solver's ``tangent`` may be an older chord)."""
        return exact_jacobian(self.model, self.x, self.action)

    @cached_property
    def wheel_responses(self):
        """``(C, bump)`` of :func:`.response_kernel.wheel_responses` at this state (one LU of the
        exact tangent for the wheel-centre compliance and every wheel's bump response), or None
        where that compiled kernel does not apply (no numba, a complex state): the compliance and
        the geometry metrics then solve with numpy. Raises LinAlgError for a singular tangent."""
        from . import response_kernel
        if not (response_kernel.AVAILABLE and np.isrealobj(self.x)):
            return None
        return response_kernel.wheel_responses(self.model, self.x, self.exact_tangent)

    @staticmethod
    def steering_channel_names(model) -> list:
        """The names of :meth:`_steering_channels` on ``model`` (none without a steering system;
        ``rack_force_N`` is every model's)."""
        st = getattr(model, "steering", None)
        if st is None:
            return []
        return list(STEERING_CHANNELS) + (["steering.assist_force_N"] if st.boost is not None else [])

    def _steering_channels(self) -> dict:
        """A steering system's channels (docs/steering.md), wheel held at the commanded angle.

        ``u`` is the gear's axial deflection along the rack axis: the rack's travel relative to the
        housing minus the commanded travel (``action.rack_mm``). The torsion bar and column, in
        series, twist by ``-(360 / c) u`` together and carry the torque ``T = -k_series (360 / c) u``:
        the torque at the held steering wheel (positive in the sense of a positive steering-wheel
        angle, which commands the rack along +rack axis). ``rack_force_N`` is the trackrods' force
        on the rack along the rack axis (the gear's axial force: the pinion's plus the assist).

        The free wheel (``st.free``): the torque is the load case's ``steering_wheel_torque_Nm``,
        the pinion's force on the rack a load pair (solver.loads.to_action), and the wheel turns
        by the pinion's angle plus the twist, ``(360 / c) rel + T / k_series``."""
        m = self.model
        st = m.steering
        det = self.details
        k = self._bushing_index[st.gear_bushing]
        ax = st.axial_direction
        u = st.axial_sign * float(det["q"][0, k, ax])
        s_cmd = float(np.real(self.action.rack_mm))
        rack_abs = float(det["trans"][0, m.entity_index(st.rack)] @ m.rack_axis)
        rel = u + s_cmd
        force = float(det["Fg"][0, k] @ m.rack_axis)
        if st.free:
            T = 1000.0 * float(self.load.steering_wheel_torque_Nm)
            force -= st.pinion_force_N(T / 1000.0)  # the trackrods hold the pinion's push
            swa = rel * st.swa_per_mm() + T / st.series_Nmm_per_deg
        else:
            T = -st.series_Nmm_per_deg * st.swa_per_mm() * u  # N*mm
            swa = s_cmd * st.swa_per_mm()
        out = {
            "rack_force_N": force,
            "steering.wheel_angle_deg": swa,
            "steering.wheel_torque_Nm": T / 1000.0,
            "steering.torsion_bar_twist_deg": T / st.torsion_bar_Nmm_per_deg,
            "steering.column_twist_deg": 0.0 if np.isinf(st.column_Nmm_per_deg) else T / st.column_Nmm_per_deg,
            "steering.rack_travel_mm": rack_abs,
            "steering.rack_travel_rel_mm": rel,
            "steering.housing_travel_mm": rack_abs - rel,
        }
        if st.boost is not None:
            out["steering.assist_force_N"] = float(st.boost(T / 1000.0))
        return out

    @cached_property
    def _bushing_index(self) -> dict:
        return {b.name: k for k, b in enumerate(self.model.bushings)}

    def _roll_channels(self, pads) -> dict:
        """An axle of one left and one right wheel: its roll, as a K&C rig measures it.

        ``roll_angle_deg``: the wheels' relative vertical travel at the contact patches over the
        design track t, ``atan((dZ_right - dZ_left) / t)``: positive when the body would roll
        right side down relative to the wheels (ISO 8855). ``roll_moment_Nm``: the moment about X
        the wheel pads' forces put into the body against that roll, ``t/2 (F_right - F_left)``
        (with pads under both wheels)."""
        m = self.model
        pair = m.left_right_wheels
        if pair is None:
            return {}
        L, R = pair
        t = float(m.hardpoints[L.contact_patch][1] - m.hardpoints[R.contact_patch][1])
        st = self.wheel_states
        zl = st[L.name].contact_patch_mm[2] - m.hardpoints[L.contact_patch][2]
        zr = st[R.name].contact_patch_mm[2] - m.hardpoints[R.contact_patch][2]
        out = {"roll_angle_deg": float(np.degrees(np.arctan((zr - zl) / t)))}
        det = self.details
        if L.name in pads and R.name in pads:
            f = det["act_force_N"][0]
            out["roll_moment_Nm"] = float(0.5 * t * (f[pads[R.name]] - f[pads[L.name]]) / 1000.0)
        return out

    # -- elements ---------------------------------------------------------------------------------
    @cached_property
    def bushings(self) -> dict:
        det = self.details
        # one copy of each array (the states own their values, apart from ``details``), each
        # bushing's entries views into it: 7 copies a step instead of 7 per bushing
        X, E, q, f = det["x"][0, :, 0].copy(), det["E"][0].copy(), det["q"][0].copy(), det["f_loc"][0].copy()
        Fg, Mg = det["Fg"][0].copy(), det["Mg"][0].copy()
        return {b.name: BushingState(b.name, X[k], E[k], q[k], f[k, :3], f[k, 3:], Fg[k], Mg[k])
                for k, b in enumerate(self.model.bushings)}

    @cached_property
    def spring_rods(self) -> dict:
        det = self.details
        out = {}
        for k, rod in enumerate(self.model.spring_rods):
            p1 = self.hardpoint_mm(f"{rod.name}/{rod.ends[0]}")
            p2 = self.hardpoint_mm(f"{rod.name}/{rod.ends[1]}")
            out[rod.name] = SpringRodState(rod.name, float(det["axial_N"][0, k]), float(det["ua"][0, k]), p1, p2)
        return out

    @cached_property
    def chassis_load(self) -> np.ndarray:
        """The wrench (Fx, Fy, Fz N; Mx, My, Mz N*mm about the GRS origin) the suspension puts into
        the chassis and the rack (the chassis reactions, with the sign of a load on the chassis)."""
        return self.details["W_ground"][0].copy()

    @cached_property
    def applied_load(self) -> np.ndarray:
        """Resultant of the applied point loads (and wheel-pad force) about the GRS origin."""
        det = self.details
        if _details_kernel.AVAILABLE and np.isrealobj(self.x):
            return _details_kernel.applied_load(det, self.action)
        a = self.action
        W = np.zeros(6)
        for e, rel, F, M in zip(a.load_entity, a.load_rel_mm, a.load_force_N, a.load_moment_Nmm):
            p = det["centre"][0, e] + det["R"][0, e] @ rel
            W[:3] += F
            W[3:] += M + cross3(p, F)
        if det["act_force_N"] is not None:
            for j, (e, rel, n) in enumerate(zip(a.act_entity, a.act_rel_mm, a.act_dir)):
                p = det["centre"][0, e] + det["R"][0, e] @ rel
                F = det["act_force_N"][0, j] * n
                W[:3] += F
                W[3:] += cross3(p, F)
        return W

    @cached_property
    def load_resultant(self):
        """(point mm, force N, moment N*mm) of the applied point loads, reduced to the first load's
        current application point (the contact patch or wheel centre in K&C use)."""
        a = self.action
        det = self.details
        if not len(a.load_entity):
            return self.contact_patch_mm, np.zeros(3), np.zeros(3)
        pts = [det["centre"][0, e] + det["R"][0, e] @ rel for e, rel in zip(a.load_entity, a.load_rel_mm)]
        p0 = pts[0]
        F = a.load_force_N.sum(axis=0)
        M = sum((Mi + cross3(p - p0, Fi) for p, Fi, Mi in zip(pts, a.load_force_N, a.load_moment_Nmm)),
                np.zeros(3))
        return p0, F, M

    def equilibrium_error(self) -> float:
        """Relative mismatch between chassis reactions and applied loads (global equilibrium)."""
        mismatch = self._reaction_mismatch()
        if mismatch is None:
            return float("nan")
        dF, dM, scale_F, scale_M = mismatch
        return float(max(dF / scale_F, dM / scale_M))

    def _reaction_mismatch(self):
        """(largest force mismatch N, largest moment mismatch N*mm, force scale, moment scale) of
        the chassis reactions against the applied loads; None when either is not finite."""
        c, a = self.chassis_load, self.applied_load
        if not (np.isfinite(c).all() and np.isfinite(a).all()):
            return None
        # six numbers: Python floats (the same IEEE operations as numpy's, a tenth of the overhead)
        c, a = c.tolist(), a.tolist()
        diff = [abs(x - y) for x, y in zip(c, a)]
        scale_F = max(abs(a[0]), abs(a[1]), abs(a[2]), 1.0)
        scale_M = max(abs(a[3]), abs(a[4]), abs(a[5]), scale_F * self.model.layout.size_mm)
        return max(diff[:3]), max(diff[3:]), scale_F, scale_M

    def balanced(self, tolerance: float) -> bool:
        """The global equilibrium check: the chassis reactions balance the applied loads to
        ``tolerance`` relative (:meth:`equilibrium_error`), or to what the solver's own tolerance
        leaves: the global imbalance is the sum of the bodies' force (and moment) balances, each
        within ``tol_N`` (``tol_Nmm``), so with little or nothing applied (a model without
        spring preload at zero load) a converged state may differ from zero by that much."""
        mismatch = self._reaction_mismatch()
        if mismatch is None:
            return False
        dF, dM, scale_F, scale_M = mismatch
        if max(dF / scale_F, dM / scale_M) <= tolerance:
            return True
        n = self.model.layout.n_entities
        allowed_F = n * self.tol_N * (1.0 + 1e-9)
        allowed_M = n * (self.tol_Nmm + 2.0 * self.model.layout.size_mm * self.tol_N) * (1.0 + 1e-9)
        return dF <= allowed_F and dM <= allowed_M


__all__ = ["Equilibrium", "exact_jacobian", "BushingState", "SpringRodState", "WheelState", "WHEEL_CHANNELS", "DIRECTIONS",
           "wheel_angles_deg"]
