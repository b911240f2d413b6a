"""The elements a suspension model is made of: bodies and spring rods (entities), bushings, wheels and anti-roll bars, as frozen records of config values (mm, N, N*mm, deg), and the names of the chassis and the rack."""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
import numpy as np
from .curves import Curve
from .wheel_axes import frame_angles, wheel_frame


GROUND = "chassis"


RACK = "rack"


DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")


def frozen_array(a):
    """``a`` as a read-only float array (the records' arrays never change once loaded)."""
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Entity:
    """A rigid body or a spring rod: six pose unknowns about its reference point."""

    name: str
    kind: str  # "body" or "spring_rod"
    reference: str  # hardpoint name of the reference point (the paper's main bushing)
    points: tuple  # hardpoint names carried by this entity
    inertia: object = None  # MassProperties (model/inertia.py) or None: massless (only modal analysis uses it)


@dataclass(frozen=True)
class Bushing:
    """A 6-DOF bushing between side A and side B at a hardpoint.

    Its local frame is ``orientation`` (3x3, columns = local axes in the GRS, from the X1Z2Y3 angles
    ``orientation_deg``) attached to side A. Deflection is side B relative to side A. A chassis or
    rack side is always side A.
    """

    name: str
    side_a: str
    side_b: str
    at: str
    position_mm: np.ndarray
    orientation_deg: tuple
    orientation: np.ndarray
    curves: tuple  # six Curve objects in DIRECTIONS order
    group: str  # "chassis" when it attaches to chassis or rack, else "wheel" (or as configured)
    friction: tuple = ()  # JenkinsFriction elements (virtual_kc.model.friction), by direction; () = none


@dataclass(frozen=True)
class SpringRod:
    """A rod between two end bushings with an axial characteristic Fa(ua).

    ``ua`` is positive in compression (end 2 moves towards end 1, paper Eq. 63-64). The axial force
    is ``axial(ua) + preload_N`` (preload scaled by the load case's preload factor).
    """

    name: str
    ends: tuple  # (end1 hardpoint, end2 hardpoint)
    length_mm: float
    axial: Curve
    preload_N: float
    role: str  # "spring", "trackrod", "link", "strut" (informational, used for channel names)
    end_bushings: tuple  # (bushing at end 1, bushing at end 2)
    friction: object = None  # axial JenkinsFriction (virtual_kc.model.friction) or None


@dataclass(frozen=True)
class WheelDeclaration:
    """One wheel of the model. A single-corner file declares one (``wheel:`` and the top-level
    ``side:``); an axle one per corner, named after the corner."""

    carrier: str  # the body whose attitude gives camber, toe and side view angle
    centre: str  # hardpoint of the wheel centre WC
    contact_patch: str  # hardpoint of the contact patch
    radius_mm: float
    width_mm: float
    name: str = "wheel"  # the wheel's name (an axle's corner name, e.g. front_left)
    side: str = "left"  # "left" (outward is +Y) or "right"
    # Two hardpoints (upper, lower) on the steering (kingpin) axis, each carried by the wheel carrier
    # or by an element bushed to it (a MacPherson's strut top mount); () = none declared, the metrics
    # then use the carrier's instantaneous screw axis under steering (virtual_kc.analysis.metrics).
    steering_axis: tuple = ()
    # The design direction of the spin axis, an outward unit vector in the vehicle frame, carried
    # by the carrier (``wheel.static_camber_deg`` / ``static_toe_deg`` or ``wheel.spin_axis``);
    # None = not declared: the carrier's design Y axis, as in the paper (virtual_kc.model.wheel_axes).
    spin_axis: tuple | None = None
    spin_axis_point: str = ""  # the hardpoint ``wheel.spin_axis`` named, "" when given by angles
    # ``wheel.tyre.vertical_rate_N_per_mm``: the tyre's vertical rate, the rate of the wheel pad under
    # this wheel in displacement control (virtual_kc.solver.loads); None = the rig's stiff pad
    tyre_vertical_rate_N_per_mm: float | None = None

    @property
    def side_sign(self) -> int:
        """+1 for a left wheel (outward is +Y), -1 for a right wheel."""
        return 1 if self.side == "left" else -1

    @property
    def has_spin_axis(self) -> bool:
        """True when the wheel declares its spin axis (then its angle channels follow that axis)."""
        return self.spin_axis is not None

    @cached_property
    def design_frame(self) -> np.ndarray:
        """The wheel frame ``W0 = [heading, spin axis (to +Y), up]`` at design (columns, vehicle
        frame; the identity without a declared axis): :func:`~.wheel_axes.wheel_frame`."""
        if self.spin_axis is None:
            return np.eye(3)
        return wheel_frame(self.spin_axis, self.side_sign)

    @cached_property
    def static_angles_deg(self) -> tuple:
        """(static camber, static toe) in deg, ISO 8855 signs: camber positive top outward
        (negative top inward), toe positive toe-in; (0, 0) without a declared axis."""
        if self.spin_axis is None:
            return 0.0, 0.0
        phi, _, psi = frame_angles(self.design_frame)  # as the channels read them: zero change at design
        return -self.side_sign * math.degrees(phi), -self.side_sign * math.degrees(psi)


@dataclass(frozen=True, eq=False)
class AntiRollBar:
    """An anti-roll bar, expanded by the loader into ordinary elements (see ``anti_roll_bars``).

    Two half-bar bodies (``arms``: the left one first) turn on ``pivot_bushings`` (rigid in
    translation, free in rotation) and are joined at the bar centre by ``torsion_bushing``, whose
    local x axis is the bar axis: rigid in every direction but the twist, which carries the bar's
    torsional characteristic. The ``drop_links`` are spring rods from each arm end to a body of
    each corner. Twist is the torsion bushing's rx deflection (deg), the right half relative to
    the left about ``axis`` (a unit vector along the line through the pivots, towards +Y for a bar
    across the car). The torsion bushing's local frame is the vehicle frame turned by the least
    rotation that lays its nearest axis (y for a bar across the car) on the bar axis.
    """

    name: str
    arms: tuple  # (left half-bar body, right half-bar body)
    pivot_bushings: tuple  # (left, right)
    torsion_bushing: str
    drop_links: tuple  # (left spring rod, right spring rod)
    attach_to: tuple  # (body of the left drop link's lower end, body of the right one's)
    axis: np.ndarray  # unit bar axis in the vehicle frame (the torsion bushing's twist axis)
    rate_Nmm_per_deg: float  # torsional rate at zero twist
    twist_direction: int = 4  # index (3 rx, 4 ry, 5 rz) of the twist in the torsion bushing's deflection


@dataclass(frozen=True)
class SteeringSystem:
    """A rack-and-pinion steering system, expanded by the loader into ordinary elements (the
    ``steering:`` block, docs/steering.md).

    Two bodies: the rack ``housing`` on its ``mount_bushings`` to the chassis, and the ``rack``
    that slides in it. The ``gear_bushing`` joins them at the pinion: stiff in the two transverse
    translations and the three rotations; along the rack axis (its local direction
    ``axial_direction``) it is the steering gear, the column and torsion bar (``k_series``, N*mm/deg
    of steering-wheel angle) seen through the pinion of c-factor ``c_mm_per_rev`` (mm of rack per
    pinion revolution), plus the power assist: rate ``k_series * 360 * 2 pi / c^2`` in N/mm. Its
    axial deflection is the rack's travel relative to the housing minus the commanded travel
    ``s_cmd = swa c / 360`` (the per-bushing prescribed offset :attr:`Layout.bushing_shift`), so
    the torsion bar twists by ``-(360 / c) u``. Every trackrod bushing that a corner connects to
    the rack connects to the ``rack`` body.
    """

    housing: str  # body name
    rack: str  # body name
    mount_bushings: tuple  # bushing names (housing to chassis)
    gear_bushing: str  # bushing name (housing side A, rack side B)
    axial_direction: int  # 0, 1, 2: the gear bushing's local axis along the rack axis
    axial_sign: float  # +1 when that local axis points along the rack axis, -1 against it
    c_mm_per_rev: float  # pinion c-factor, mm of rack travel per revolution
    torsion_bar_Nmm_per_deg: float
    column_Nmm_per_deg: float  # math.inf: a rigid column
    boost: object = None  # the assist force curve of torsion-bar torque (N per N*m), None: no assist
    pinion: str = ""  # the gear bushing's hardpoint (where the pinion meshes)
    free: bool = False  # the rig's free-wheel mode: the gear's axial rate removed, its force prescribed

    def pinion_force_N(self, torque_Nm: float) -> float:
        """The force on the rack along +rack axis of a torsion-bar torque (N*m): the pinion's
        ``T 2 pi / c`` plus the assist ``F_assist(T)``."""
        f = 1000.0 * torque_Nm * 2.0 * math.pi / self.c_mm_per_rev
        return f + (float(self.boost(torque_Nm)) if self.boost is not None else 0.0)

    @property
    def series_Nmm_per_deg(self) -> float:
        """The column and the torsion bar in series, N*mm per deg of steering-wheel angle."""
        inv = 1.0 / self.torsion_bar_Nmm_per_deg + (0.0 if math.isinf(self.column_Nmm_per_deg)
                                                   else 1.0 / self.column_Nmm_per_deg)
        return 1.0 / inv

    @property
    def gear_rate_N_per_mm(self) -> float:
        """The gear's axial rate without assist: ``k_series (360 / c) (2 pi / c)`` in N/mm (a
        torque T in N*mm on the pinion pushes the rack with T 2 pi / c; the twist per mm of rack
        travel is 360 / c deg)."""
        return self.series_Nmm_per_deg * 360.0 * 2.0 * math.pi / self.c_mm_per_rev ** 2

    def swa_per_mm(self) -> float:
        """Steering-wheel angle per mm of commanded rack travel, deg/mm (360 / c)."""
        return 360.0 / self.c_mm_per_rev
