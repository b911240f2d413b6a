"""Rotations in the paper's convention: Tait-Bryan X1Z2Y3 (Eq. 4 and 27).

``R(a, b, c) = rotx(a) @ rotz(c) @ roty(b)`` with ``a, b, c`` the rotations about x, y and z.
The OCR copy of the paper labels the matrices of Eq. 6 and 7 the wrong way round; here
``rotz`` and ``roty`` are the standard right-handed rotations about z and y.

All functions accept arrays of angles with any leading shape, real or complex (the complex
step differentiates straight through them). Angles are radians.
"""
from __future__ import annotations

import numpy as np


def cross3(a, b) -> np.ndarray:
    """a x b of two 3-vectors: np.cross's arithmetic (the same values), without its overhead for
    one pair (np.cross costs ten times more)."""
    a1, a2, a3 = a
    b1, b2, b3 = b
    return np.array([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1])


def matrix_from_angles(ang):
    """Rotation matrices (..., 3, 3) from angles (..., 3) = (about x, about y, about z), radians."""
    a, b, c = ang[..., 0], ang[..., 1], ang[..., 2]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    R = np.empty(ang.shape[:-1] + (3, 3), dtype=np.result_type(ang, float))
    R[..., 0, 0] = cc * cb
    R[..., 0, 1] = -sc
    R[..., 0, 2] = cc * sb
    R[..., 1, 0] = ca * sc * cb + sa * sb
    R[..., 1, 1] = ca * cc
    R[..., 1, 2] = ca * sc * sb - sa * cb
    R[..., 2, 0] = sa * sc * cb - ca * sb
    R[..., 2, 1] = sa * cc
    R[..., 2, 2] = sa * sc * sb + ca * cb
    return R


def angles_from_matrix(R):
    """X1Z2Y3 angles (..., 3) = (about x, about y, about z) of rotation matrices (..., 3, 3).

    Valid for rotations below 90 deg about each axis (always the case for bushing deflections and
    wheel attitude changes); written with arctan instead of arctan2 so it stays complex-analytic.
    """
    c = np.arcsin(-R[..., 0, 1])
    a = np.arctan(R[..., 2, 1] / R[..., 1, 1])
    b = np.arctan(R[..., 0, 2] / R[..., 0, 0])
    return np.stack([a, b, c], axis=-1)


def matrix_from_angles_deg(ang_deg):
    return matrix_from_angles(np.deg2rad(np.asarray(ang_deg, float)))


def angles_deg(R) -> tuple:
    """The X1Z2Y3 angles of the rotation matrix ``R`` in deg, as plain floats (-0.0 made 0.0)."""
    return tuple(float(a) + 0.0 for a in np.rad2deg(angles_from_matrix(R)))
