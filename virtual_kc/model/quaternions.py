"""Unit quaternions (x, y, z, w) as tuples of floats, for the sinks that draw or publish poses.

The operations of scipy.spatial.transform.Rotation the sinks need (same formulas: from_matrix
with the SVD orthogonalisation of a matrix that is not orthonormal to 1e-12, Shepperd's branch
choice, compose, inv, as/from_rotvec with their small-angle series, apply), without importing
scipy.spatial (0.1 s) and without its per-call overhead.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np


def quat_from_matrix(matrix: Any) -> tuple[float, float, float, float]:
    """Nearest proper rotation to a (near-orthonormal) 3x3 matrix, as a quaternion."""
    m = np.asarray(matrix, dtype=np.float64).reshape(3, 3)
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if det <= 0.0:
        raise ValueError(f"non-positive determinant (left-handed or null frame) in {m.tolist()}")
    gram = m @ m.T
    if not np.all(np.abs(gram - np.eye(3)) <= 1e-12 + 1e-5 * np.eye(3)):
        u, _, vt = np.linalg.svd(m)
        (a, b, c), (d, e, f), (g, h, i) = (u @ vt).tolist()
    trace = a + e + i
    decision = (a, e, i, trace)
    choice = decision.index(max(decision))
    if choice == 0:
        q = (1.0 - trace + 2.0 * a, d + b, g + c, h - f)
    elif choice == 1:
        q = (d + b, 1.0 - trace + 2.0 * e, h + f, c - g)
    elif choice == 2:
        q = (g + c, h + f, 1.0 - trace + 2.0 * i, d - b)
    else:
        q = (h - f, c - g, d - b, 1.0 + trace)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_mul(p: tuple, q: tuple) -> tuple[float, float, float, float]:
    """``p * q`` (apply q first, then p), as ``Rotation.__mul__``."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    cx, cy, cz = py * qz - pz * qy, pz * qx - px * qz, px * qy - py * qx
    return (pw * qx + qw * px + cx, pw * qy + qw * py + cy, pw * qz + qw * pz + cz,
            pw * qw - px * qx - py * qy - pz * qz)


def quat_inv(q: tuple) -> tuple[float, float, float, float]:
    return (-q[0], -q[1], -q[2], q[3])


def quat_as_rotvec(q: tuple) -> tuple[float, float, float]:
    x, y, z, w = q
    if w < 0 or (w == 0 and (x < 0 or (x == 0 and (y < 0 or (y == 0 and z < 0))))):
        x, y, z, w = -x, -y, -z, -w
    angle = 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    if angle <= 1e-3:
        a2 = angle * angle
        scale = 2.0 + a2 / 12.0 + 7.0 * a2 * a2 / 2880.0
    else:
        scale = angle / math.sin(angle / 2.0)
    return (scale * x, scale * y, scale * z)


def quat_from_rotvec(v: Sequence[float]) -> tuple[float, float, float, float]:
    x, y, z = v
    angle = math.sqrt(x * x + y * y + z * z)
    if angle <= 1e-3:
        a2 = angle * angle
        scale = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
    else:
        scale = math.sin(angle / 2.0) / angle
    return (x * scale, y * scale, z * scale, math.cos(angle / 2.0))


def quat_matrix(q: tuple) -> np.ndarray:
    x, y, z, w = q
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]])
