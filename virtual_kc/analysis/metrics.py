"""Suspension geometry metrics of one wheel in one (deformed) state: caster, kingpin inclination,
scrub radius, trail, kingpin offset, swing arms and instant centres, roll centre height,
anti-dive / anti-lift / anti-squat and spring motion ratios.

Two layers, both without ROS:

- :func:`geometry_channels` is a pure function of plain data: the wheel declaration and its side,
  the design and the deformed hardpoints (keyed ``"body/point"`` like
  :attr:`~virtual_kc.analysis.result.SolveResult.hardpoints_mm`), the carrier's rotation, the vehicle
  data, and the carrier's instantaneous motion (:class:`Twist`) under bump and, where no steering
  axis is declared, under steering. It returns channels with units in their names.
- :func:`carrier_twists` gets those twists from the tangent stiffness of a state
  (``dU/ds = -J^-1 df/ds``) and :func:`state_metrics` / :func:`design_metrics` put the two together
  for a solve result or for the design position.

Frame and units: the paper's vehicle frame (X forward, Y left, Z up, origin at the front axle
centre), mm and deg. Every metric is computed in the frame of the wheel mirrored onto the left side
(``y -> side_sign * y``), so a right wheel reports what its mirror-image left wheel reports.

Definitions and signs (SAE J670 / ISO 8855 as Adams/Car uses them; ``docs/geometry_metrics.md``):

- ``caster_deg``: steering-axis angle in the side view (XZ plane), positive top rearward.
- ``kingpin_inclination_deg``: steering-axis angle in the front view (YZ plane), positive top inboard.
- The ground is the horizontal plane through the (deformed) contact patch CP; the wheel heading
  ``h`` is the horizontal direction of the spin axis turned forward (the declared spin axis,
  carried by the carrier, else the carrier's Y axis; :mod:`virtual_kc.model.wheel_axes`), ``l`` the horizontal
  outboard direction normal to it. G is where the steering axis meets the ground.
  ``scrub_radius_mm = -(G - CP).l`` (positive when G is inboard of CP),
  ``caster_trail_mm = (G - CP).h`` (mechanical trail, positive when G is ahead of CP),
  ``kingpin_offset_wc_mm``: the same lateral distance at wheel-centre height, from the axis to the
  wheel centre WC (positive when the axis passes inboard of WC).
- Instant centres from the carrier's motion under a vertical contact-patch force (what a rig's bump
  sweep does; with rigid links exactly the kinematic instant centres): in the front view the
  instant centre of the contact patch's motion (``omega_x``, ``v_y``, ``v_z``), in the side view
  (``omega_y``, ``v_x``, ``v_z``). ``fv_swing_arm_mm``: CP to front-view IC, positive when the IC is
  inboard; ``sv_swing_arm_mm``: CP to side-view IC, positive when the IC is behind the patch;
  ``*_ic_height_mm`` above the ground.
- ``roll_centre_height_mm``: height above the ground where the line CP to front-view IC crosses the
  vehicle centre plane Y = 0 (a mirror-symmetric axle: both sides' lines meet there). Computed as
  ``y_CP * v_y / v_z`` (that line is normal to the patch's front-view velocity), finite also when
  the IC is at infinity. Lengths beyond 1 km (parallel arms) are reported as +-1 km
  (:data:`MAX_LENGTH_mm`): every channel stays finite.
- Anti-features (``vehicle:`` block needed), in %: ``100 * fraction * tan(theta) * wheelbase /
  cg_height`` with ``tan(theta)`` the slope of the line from the force's point (CP for outboard
  brakes, WC for inboard brakes and for traction) to the side-view IC. Front wheel: ``anti_dive_pct``
  (braking) and ``anti_lift_pct`` (traction); rear wheel: ``anti_lift_pct`` (braking) and
  ``anti_squat_pct`` (traction). The slope is that of the normal to the point's side-view velocity.
- ``<rod>.motion_ratio``: spring (or strut) compression per unit wheel-centre bump travel, under the
  same vertical contact-patch force.
- ``dTrack_cp_mm``: outward lateral displacement of the contact patch (tread change), beside the
  wheel-centre ``dTrack_mm``; ``dSteer_deg``: road-wheel steer angle change (ISO 8855: the angle
  of the wheel heading, the wheel plane's intersection with the ground, to the X axis; positive to
  the left on both sides).

Steering axis: the two declared points ``wheel.steering_axis`` (each taken on the carrier, else on
the element bushed to it that carries it), else the carrier's instantaneous screw axis relative to
the chassis under steering (rack travel; with no rack, a lengthening of the trackrod-role rod) with
the spring travel locked (every spring and strut rod held at its length), as Adams/Car's "instant
axis" locks the spring travel.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, replace

import numpy as np

from ..model.rotations import cross3, matrix_from_angles
from ..solver.result import exact_jacobian
from ..model.wheel_axes import frame_angles

SPRING_ROLES = ("spring", "strut")
_H = 1e-30  # complex step
_RACK_STEP_mm = 1e-3  # central difference in rack travel: truncation ~1e-7 relative, rounding ~1e-12
AXIS_CHANNELS = ("caster_deg", "kingpin_inclination_deg", "scrub_radius_mm", "caster_trail_mm",
                 "kingpin_offset_wc_mm")
MAX_LENGTH_mm = 1.0e6  # swing arms, instant-centre and roll-centre heights beyond 1 km are reported as +-1 km
DISPLACEMENT_CHANNELS = ("dTrack_cp_mm", "dSteer_deg")  # zero at design by definition
BUMP_CHANNELS = ("fv_swing_arm_mm", "fv_ic_height_mm", "sv_swing_arm_mm", "sv_ic_height_mm",
                 "roll_centre_height_mm")


@dataclass(frozen=True)
class Twist:
    """The carrier's instantaneous motion per unit input: angular velocity ``omega`` (rad per unit),
    the velocity ``velocity_mm`` (mm per unit) of the point ``point_mm`` (current position, mm), and
    the rates of the spring rods' axial deformation ``rod_rates`` (mm per unit, compression positive)."""

    omega: np.ndarray
    point_mm: np.ndarray
    velocity_mm: np.ndarray
    rod_rates: dict

    def velocity_of(self, p) -> np.ndarray:
        return self.velocity_mm + cross3(self.omega, np.asarray(p, float) - self.point_mm)

    def scaled(self, k: float) -> "Twist":
        return Twist(self.omega * k, self.point_mm, self.velocity_mm * k, {n: v * k for n, v in self.rod_rates.items()})

    def axis(self):
        """(point on the screw axis nearest ``point_mm``, unit direction) in mm, or None if it does not rotate."""
        w2 = float(self.omega @ self.omega)
        if not w2 > 0.0:
            return None
        return self.point_mm + cross3(self.omega, self.velocity_mm) / w2, self.omega / math.sqrt(w2)


def point_of(hardpoints: dict, name: str, carrier: str) -> np.ndarray:
    """A hardpoint's deformed position: on the carrier if it carries it, else on the first element that does."""
    key = f"{carrier}/{name}"
    if key in hardpoints:
        return np.asarray(hardpoints[key], float)
    tail = "/" + name
    for k, v in hardpoints.items():
        if k.endswith(tail):
            return np.asarray(v, float)
    raise KeyError(name)


def geometry_channels(wheel, side_sign: int, design_hardpoints, hardpoints, rotation, *, vehicle=None,
                      bump: Twist | None = None, steer: Twist | None = None) -> dict:
    """The geometry channels of one wheel (see the module docstring for every definition).

    ``wheel``: a :class:`~virtual_kc.model.elements.WheelDeclaration`; ``side_sign``: +1 left, -1 right;
    ``design_hardpoints``: name -> (3,) design positions (mm); ``hardpoints``: ``"body/point"`` ->
    (3,) deformed positions (mm); ``rotation``: the carrier's (3, 3) rotation (columns = carrier axes
    in the vehicle frame); ``vehicle``: :class:`~virtual_kc.model.vehicle.VehicleData` or None;
    ``bump``: the carrier's :class:`Twist` under a vertical contact-patch force; ``steer``: under
    steering (used only when ``wheel.steering_axis`` is empty). Channels that lack their input
    (no vehicle data, no twist) are left out.
    """
    s = 1.0 if side_sign >= 0 else -1.0
    M = np.array([1.0, s, 1.0])  # mirror onto the left side: points and velocities M*v, angular velocity s*M*w
    c = wheel.carrier
    cp = M * point_of(hardpoints, wheel.contact_patch, c)
    wc = M * point_of(hardpoints, wheel.centre, c)
    cp0 = M * np.asarray(design_hardpoints[wheel.contact_patch], float)
    R = np.asarray(rotation, float)
    if getattr(wheel, "spin_axis", None) is None:  # the carrier's Y axis
        spin = M * (s * R[:, 1])  # outboard spin axis, mirrored
        # the wheel heading (wheel plane x ground) from the carrier's spin axis, in the vehicle frame
        steer_deg = float(math.degrees(math.atan2(-R[0, 1], R[1, 1])))
    else:  # the declared spin axis, carried by the carrier (virtual_kc.model.wheel_axes)
        W0 = wheel.design_frame
        A = R @ W0  # the wheel frame: its Y column is the deformed spin axis, turned to +Y
        spin = M * (s * A[:, 1])
        steer_deg = math.degrees(frame_angles(A)[2] - frame_angles(W0)[2])  # the heading psi, from design
    h = np.array([spin[1], -spin[0], 0.0])  # heading: spin x Z, horizontal, forward
    h /= math.hypot(h[0], h[1])
    lat = np.array([-h[1], h[0], 0.0])  # Z x heading: outboard
    zg = cp[2]
    ch = {"dTrack_cp_mm": float(cp[1] - cp0[1]), "dSteer_deg": steer_deg}

    axis = None
    if wheel.steering_axis:
        a = M * point_of(hardpoints, wheel.steering_axis[0], c)
        b = M * point_of(hardpoints, wheel.steering_axis[1], c)
        axis = (b, a - b)
    elif steer is not None:
        found = _mirrored(steer, M, s).axis()
        axis = found
    if axis is not None:
        b, u = axis
        u = np.asarray(u, float) / np.linalg.norm(u)
        if u[2] < 0:
            u = -u
        if abs(u[2]) > 1e-12:
            g = b + u * (zg - b[2]) / u[2]  # meets the ground
            p = b + u * (wc[2] - b[2]) / u[2]  # at wheel-centre height
            d = g - cp
            ch.update({
                "caster_deg": math.degrees(math.atan2(-u[0], u[2])),
                "kingpin_inclination_deg": math.degrees(math.atan2(-u[1], u[2])),
                "scrub_radius_mm": float(-(d @ lat)),
                "caster_trail_mm": float(d @ h),
                "kingpin_offset_wc_mm": float((wc - p) @ lat),
            })
    if bump is not None:
        tw = _mirrored(bump, M, s)
        v_wc = tw.velocity_of(wc)
        if abs(v_wc[2]) > 0.0:
            tw = tw.scaled(1.0 / v_wc[2])  # per mm of wheel-centre bump travel
            v_wc = tw.velocity_of(wc)
            v_cp = tw.velocity_of(cp)
            w = tw.omega
            ch.update({
                "fv_swing_arm_mm": _ratio(v_cp[2], w[0]),
                "fv_ic_height_mm": _ratio(v_cp[1], w[0]),
                "sv_swing_arm_mm": _ratio(-v_cp[2], w[1]),
                "sv_ic_height_mm": _ratio(-v_cp[0], w[1]),
                "roll_centre_height_mm": _ratio(cp[1] * v_cp[1], v_cp[2]),
            })
            if vehicle is not None:
                front = vehicle.is_front(cp[0])
                sgn = 1.0 if front else -1.0  # the side-view line rises towards the vehicle's centre
                lever = vehicle.wheelbase_mm / vehicle.cg_height_mm * 100.0
                v_brake = v_cp if vehicle.brakes == "outboard" else v_wc
                tan_brake = _ratio(sgn * v_brake[0], v_brake[2])
                tan_drive = _ratio(sgn * v_wc[0], v_wc[2])
                if front:
                    ch["anti_dive_pct"] = vehicle.brake_front_fraction * tan_brake * lever
                    ch["anti_lift_pct"] = vehicle.drive_front_fraction * tan_drive * lever
                else:
                    ch["anti_lift_pct"] = (1.0 - vehicle.brake_front_fraction) * tan_brake * lever
                    ch["anti_squat_pct"] = (1.0 - vehicle.drive_front_fraction) * tan_drive * lever
            for name, rate in tw.rod_rates.items():
                ch[f"{name}.motion_ratio"] = float(rate)
    return ch


def axle_roll_centre(left_cp_mm, left_velocity, right_cp_mm, right_velocity):
    """Kinematic roll centre of an axle from both sides' front-view lines, in the vehicle frame.

    Each wheel's line runs through its contact patch normal to the patch's front-view velocity
    under bump (``(v_y, v_z)``: the line contact patch to front-view instant centre); the roll
    centre is where the two lines cross. Arguments are (3,) positions (mm) and velocities (any
    common scale) in the vehicle frame, not mirrored. Returns ``(y_mm, z_mm)``, or None for
    parallel lines. On a mirror-symmetric axle it lies on Y = 0 at the single-corner
    ``roll_centre_height_mm`` above a level ground.
    """
    p = [np.array([c[1], c[2]], float) for c in (left_cp_mm, right_cp_mm)]
    d = [np.array([-v[2], v[1]], float) for v in (left_velocity, right_velocity)]  # normal to (v_y, v_z)
    a = np.column_stack([d[0], -d[1]])
    if abs(np.linalg.det(a)) <= 1e-12 * np.linalg.norm(d[0]) * np.linalg.norm(d[1]):
        return None
    t = np.linalg.solve(a, p[1] - p[0])
    y, z = p[0] + t[0] * d[0]
    return float(y), float(z)



def _ratio(a, b) -> float:
    """a / b, finite: beyond MAX_LENGTH_mm (parallel arms, an instant centre at infinity) it is
    reported as +-MAX_LENGTH_mm, so a step of a symmetric linkage stays a valid, publishable step."""
    a, b = float(a), float(b)
    if abs(a) <= MAX_LENGTH_mm * abs(b):
        return a / b if b != 0.0 else 0.0
    return math.copysign(MAX_LENGTH_mm, a) * math.copysign(1.0, b)


def _mirrored(t: Twist, M, s) -> Twist:
    return Twist(s * M * t.omega, M * t.point_mm, M * t.velocity_mm, t.rod_rates)


# ------------------------------------------------------------------------------------------------
# twists from the tangent stiffness
# ------------------------------------------------------------------------------------------------

def _twist(model, U, dU, rods, carrier) -> Twist:
    L = model.layout
    e = L.entity_index[carrier]
    ang = np.asarray(U[6 * e + 3: 6 * e + 6], float)
    R = matrix_from_angles(ang)
    dR = matrix_from_angles(ang + 1j * _H * dU[6 * e + 3: 6 * e + 6]).imag / _H
    W = dR @ R.T
    omega = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
    centre = L.ref_mm[e] + U[6 * e: 6 * e + 3]
    rates = {r.name: float(dU[6 * L.n_entities + k]) for k, r in enumerate(model.spring_rods) if r.name in rods}
    return Twist(omega, np.asarray(centre, float), np.asarray(dU[6 * e: 6 * e + 3], float), rates)


def steering_input(model, U, action):
    """d residual / d steering input at ``U``: rack travel (per mm) when a bushing attaches to the
    rack, else a lengthening of the (first) trackrod-role rod (per mm); None when there is neither."""
    from ..solver import kernel
    from ..model.equations import evaluate
    if model.has_rack:  # a prescribed rack, or a steering system's commanded travel
        if kernel.AVAILABLE:  # central difference of the compiled residual
            d = _RACK_STEP_mm
            U = np.asarray(U, float)
            return (kernel.residual(model, U, replace(action, rack_mm=action.rack_mm + d))
                    - kernel.residual(model, U, replace(action, rack_mm=action.rack_mm - d))) / (2.0 * d)
        a = replace(action, rack_mm=action.rack_mm + 1j * _H)
        return evaluate(model, np.asarray(U, complex)[None, :], a)[0].imag / _H
    L = model.layout
    for k, r in enumerate(model.spring_rods):
        if r.role == "trackrod":
            ua = np.asarray(U[6 * L.n_entities:], complex)
            ua[k] += 1j * _H
            rate = L.rod_axial.evaluate(ua[None, :])[0, k].imag / _H  # dFa/dua of this rod
            df = np.zeros(model.n_unknowns)
            df[6 * L.n_entities + k] = -rate  # a longer free length compresses the rod: Fa(ua + delta)
            return df
    return None


def carrier_twists(model, U, action, J=None, *, wheel=None, steer: bool | None = None, bump_dU=None) -> dict:
    """The carrier's :class:`Twist` under a vertical contact-patch force (``"bump"``, per N) and,
    when ``steer`` (default: no steering axis declared), under steering with the spring travel locked
    (``"steer"``, per mm of input). ``J``: df/dU at ``U`` (computed when None); ``wheel``: the
    :class:`~virtual_kc.model.elements.WheelDeclaration` (default ``model.wheel``); ``bump_dU``: the
    state's response to that force, ``-J^-1 df``, when the caller has it already
    (``SolveResult.wheel_responses``, solved with the compliance in one LU)."""
    wheel = wheel or model.wheel
    U = np.asarray(U, float)
    if J is None:
        J = exact_jacobian(model, U, action)
    L = model.layout
    nE = L.n_entities
    # the springs of this wheel's corner (an axle's other corner has its own)
    springs = {r.name for r in model.spring_rods
               if r.role in SPRING_ROLES and model.element_wheel.get(r.name, wheel.name) == wheel.name}
    if bump_dU is None:
        e = L.entity_index[wheel.carrier]
        R = matrix_from_angles(U[6 * e + 3: 6 * e + 6])
        arm = R @ (model.hardpoints[wheel.contact_patch] - L.ref_mm[e])
        df = np.zeros(model.n_unknowns)
        df[6 * e + 2] = 1.0
        df[6 * e + 3: 6 * e + 6] = cross3(arm, [0.0, 0.0, 1.0])
        dU_bump = -np.linalg.solve(J, df)
    else:
        dU_bump = np.asarray(bump_dU, float)
    out = {"bump": _twist(model, U, dU_bump, springs, wheel.carrier)}
    for bar in model.anti_roll_bars:  # the bar's arm on this wheel's side: its rotation per unit bump force
        for arm, body in zip(bar.arms, bar.attach_to):
            if model.element_wheel.get(body) == wheel.name:
                out[f"arm:{bar.name}"] = _twist(model, U, dU_bump, (), arm)
    if steer is None:
        steer = not wheel.steering_axis
    if steer:
        dfs = steering_input(model, U, action)
        if dfs is not None:
            keep = np.ones(model.n_unknowns, bool)
            for k, r in enumerate(model.spring_rods):
                if r.name in springs:
                    keep[6 * nE + k] = False  # spring travel locked: its length fixed, its force a reaction
            dU = np.zeros(model.n_unknowns)
            dU[keep] = -np.linalg.solve(J[np.ix_(keep, keep)], dfs[keep])
            out["steer"] = _twist(model, U, dU, (), wheel.carrier)
    return out


def design_hardpoints(model) -> dict:
    """The design positions keyed ``"body/point"``, like ``SolveResult.hardpoints_mm`` at rest."""
    return {f"{e.name}/{p}": np.asarray(model.hardpoints[p], float) for e in model.entities for p in e.points}


def state_metrics(result, J=None, *, wheel=None, side_sign=None, twists=None) -> dict:
    """The geometry channels of a :class:`~virtual_kc.analysis.result.SolveResult`'s state, for
    ``wheel`` (default the model's) on ``side_sign`` (default the model's); ``twists``: that
    wheel's :func:`carrier_twists` when the caller has them already."""
    m = result.model
    wheel = wheel or m.wheel
    tw = twists or carrier_twists(m, result.x, result.action, J, wheel=wheel)
    return geometry_channels(wheel, m.side_sign if side_sign is None else side_sign, m.hardpoints,
                             result.hardpoints_mm, result.body_pose(wheel.carrier)[1], vehicle=m.vehicle,
                             bump=tw["bump"], steer=tw.get("steer"))


def design_metrics(model, *, wheel=None, side_sign=None) -> dict:
    """The geometry channels at the design position (hardpoints as given, nothing applied, no preload)."""
    from ..model.equations import Action
    wheel = wheel or model.wheel
    U = np.zeros(model.n_unknowns)
    tw = carrier_twists(model, U, Action(), wheel=wheel)
    return geometry_channels(wheel, model.side_sign if side_sign is None else side_sign, model.hardpoints,
                             design_hardpoints(model), np.eye(3), vehicle=model.vehicle, bump=tw["bump"],
                             steer=tw.get("steer"))


KINEMATIC_SCALE = 1.0e6  # the rigid-link limit: bushing translations and trackrods 1e6 x stiffer


def kinematic_model(model):
    """``model`` at the rigid-link limit: every bushing's translational curves and every
    trackrod-role rod's axial curve scaled by :data:`KINEMATIC_SCALE` (the springs, struts, bars,
    beams and the bushings' rotational rates as they are). Its instant centres are the linkage's kinematic
    ones, a hand construction's; ``model``'s own include the bushings' and trackrod's compliance
    under the bump force, as a rig's bounce test measures them. Built once per model (an axle's
    wheels share it)."""
    try:
        return _KINEMATIC_MODELS[model]
    except KeyError:
        pass
    m = model.with_translational_scale(KINEMATIC_SCALE)
    if any(r.role == "trackrod" for r in m.spring_rods):
        m = m.with_rod_axial_scale(KINEMATIC_SCALE, "trackrod")
    _KINEMATIC_MODELS[model] = m
    return m


_KINEMATIC_MODELS = weakref.WeakKeyDictionary()  # model -> its kinematic_model


def kinematic_design_metrics(model, *, wheel=None, side_sign=None) -> dict:
    """The instant-centre channels (:data:`BUMP_CHANNELS`) at the design position with rigid links
    (:func:`kinematic_model`)."""
    wheel = wheel or model.wheel
    d = design_metrics(kinematic_model(model), wheel=wheel, side_sign=side_sign)
    return {k: d[k] for k in BUMP_CHANNELS}


def steering_axis_source(model, wheel=None) -> str:
    """How the metrics get the steering axis: ``"declared [A, B]"`` or the screw axis' input."""
    wheel = wheel or model.wheel
    if wheel.steering_axis:
        return "declared [" + ", ".join(wheel.steering_axis) + "]"
    if model.has_rack:
        return "screw axis under rack travel, spring travel locked"
    if any(r.role == "trackrod" for r in model.spring_rods):
        return "screw axis under trackrod lengthening, spring travel locked"
    return "none (no rack and no trackrod)"


__all__ = ["Twist", "KINEMATIC_SCALE", "kinematic_model", "kinematic_design_metrics", "axle_roll_centre", "nan_metrics", "geometry_channels", "carrier_twists", "state_metrics", "design_metrics", "design_hardpoints",
           "steering_input", "steering_axis_source", "point_of", "AXIS_CHANNELS", "BUMP_CHANNELS", "MAX_LENGTH_mm",
           "DISPLACEMENT_CHANNELS"]


def nan_metrics(model) -> dict:
    """The channel set of :func:`state_metrics` for ``model``, every value NaN (a singular tangent)."""
    return {k: math.nan for k in design_metrics(model)}
