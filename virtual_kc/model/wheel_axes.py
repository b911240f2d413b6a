"""The wheel's spin axis and its angles, as ISO 8855 (and Adams/Car, and the rigs) define them.

A wheel declares the design direction of its spin axis (``wheel.static_camber_deg`` and
``static_toe_deg``, or ``wheel.spin_axis``: a second hardpoint on the axis, outboard of the wheel
centre). The axis is a vector of the wheel carrier: it turns with the carrier's rotation ``R``
(``a = R a0``). Without a declaration the axis is the carrier's design Y axis, as in the paper.

Vectors and frames (vehicle frame: X forward, Y left, Z up):

- ``a``: the *outward* unit spin axis (+Y-ish on a left wheel, -Y-ish on a right wheel).
- The wheel frame ``W = [f, e, u]``: ``e = side_sign * a`` (the spin axis turned to +Y, like the
  carrier's Y axis), ``f = e x Z / |e x Z|`` (the heading: the wheel plane's intersection with the
  ground, forward) and ``u = f x e`` (up in the wheel plane). With the axis along Y, ``W = I``.
  Its design value ``W0 = Rz(psi0) Rx(phi0)``.

Angles of the wheel frame ``A = R W0 = Rz(psi) Rx(phi) Ry(theta)`` (Z1X2Y3; exact, not linearised):

- ``psi``: the heading's angle to X in the top view (the ISO road-wheel steer angle, positive to
  the left), ``atan2(-A[0,1], A[1,1])``; toe (positive toe-in) is ``-side_sign * psi``.
- ``phi``: the wheel plane's inclination to the vertical, ``asin(A[2,1])``, i.e. the true (ISO
  8855) inclination angle, not its front-view projection; camber (positive top outward, so
  negative top inward) is ``-side_sign * phi``.
- ``theta``: the rotation about the spin axis; the side view angle change is ``-theta``.

So, with ``a`` the deformed outward axis: ``toe = atan2(a_x, side_sign * a_y)`` and
``camber = asin(-a_z)``, exactly.
"""
from __future__ import annotations

import math

import numpy as np


def spin_axis_from_angles(static_camber_deg: float, static_toe_deg: float, side_sign: int) -> tuple:
    """The outward unit spin axis of a wheel with these static camber (positive top outward) and
    toe (positive toe-in) angles, deg, on side ``side_sign`` (+1 left, -1 right)."""
    c, t = math.radians(static_camber_deg), math.radians(static_toe_deg)
    s = 1.0 if side_sign >= 0 else -1.0
    return (math.sin(t) * math.cos(c), s * math.cos(t) * math.cos(c), -math.sin(c))


def static_angles_deg(spin_axis, side_sign: int) -> tuple:
    """(camber, toe) in deg of an outward unit spin axis (the inverse of :func:`spin_axis_from_angles`)."""
    ax, ay, az = (float(v) for v in spin_axis)
    s = 1.0 if side_sign >= 0 else -1.0
    return math.degrees(math.asin(max(-1.0, min(1.0, -az)))), math.degrees(math.atan2(ax, s * ay))


def wheel_frame(spin_axis, side_sign: int) -> np.ndarray:
    """The wheel frame ``[f, e, u]`` (columns) of an outward unit spin axis (module docstring)."""
    s = 1.0 if side_sign >= 0 else -1.0
    e = s * np.asarray(spin_axis, float)
    f = np.array([e[1], -e[0], 0.0])  # e x Z
    f /= math.hypot(f[0], f[1])
    u = np.array([f[1] * e[2] - f[2] * e[1], f[2] * e[0] - f[0] * e[2], f[0] * e[1] - f[1] * e[0]])
    W = np.column_stack([f, e, u])
    W.setflags(write=False)
    return W


def frame_angles(A) -> tuple:
    """(phi, theta, psi) in rad of a wheel frame ``A = Rz(psi) Rx(phi) Ry(theta)`` (module docstring)."""
    A01, A11, A21 = float(A[0, 1]), float(A[1, 1]), float(A[2, 1])
    phi = math.atan2(A21, math.hypot(A01, A11))
    psi = math.atan2(-A01, A11)
    theta = math.atan2(-float(A[2, 0]), float(A[2, 2]))
    return phi, theta, psi


def frame_angles_analytic(A):
    """:func:`frame_angles` written with arcsin and arctan (complex-analytic for the complex step;
    valid for |psi|, |theta| below 90 deg), on arrays (..., 3, 3)."""
    phi = np.arcsin(A[..., 2, 1])
    psi = np.arctan(-A[..., 0, 1] / A[..., 1, 1])
    theta = np.arctan(-A[..., 2, 0] / A[..., 2, 2])
    return np.stack([phi, theta, psi], axis=-1)


__all__ = ["spin_axis_from_angles", "static_angles_deg", "wheel_frame", "frame_angles", "frame_angles_analytic"]
