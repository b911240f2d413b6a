"""Mass properties of the model's elements (optional; only the modal analysis uses them).

A body or spring rod may carry an ``inertia`` block (a spring rod also ``end_masses_kg``)::

    inertia:
      mass_kg: 25.0                 # upright + hub + brake + wheel and tyre
      centre_of_mass: WC            # a hardpoint name or [x, y, z] in mm (vehicle frame, design position)
      inertia_kgmm2: {xx: 1.2e6, yy: 2.0e6, zz: 1.2e6}   # tensor about the centre of mass, vehicle frame
      # or principal moments and the X1Z2Y3 angles of the principal axes in the vehicle frame:
      # inertia_kgmm2: {principal: [1.2e6, 2.0e6, 1.2e6], axes_deg: [0, 0, 10]}
    end_masses_kg: [0.5, 1.0]       # spring rods only: point masses at end 1 and end 2

Units: kg, mm, kg*mm^2 (1 kg*m^2 = 1e6 kg*mm^2). The tensor's off-diagonal entries are the tensor's
own entries (``xy`` = -integral of x*y dm), not the "products of inertia" with a minus sign in front.
Leaving ``inertia_kgmm2`` out makes the element a point mass at its centre of mass. The tensor
must be symmetric positive semi-definite and satisfy the triangle inequalities of a real body.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import matrix_from_angles_deg

MAX_MASS_kg = 1.0e4
MAX_INERTIA_kgmm2 = 1.0e12
INERTIA_KEYS = ("mass_kg", "centre_of_mass", "inertia_kgmm2", "description")


@dataclass(frozen=True, eq=False)
class MassProperties:
    """Mass, centre of mass (mm, vehicle frame, design position) and inertia tensor (kg*mm^2,
    about the centre of mass, vehicle frame axes, design orientation) of one element, plus a spring
    rod's point masses at its two ends (kg; the end-2 mass moves with the rod's axial deformation)."""

    mass_kg: float = 0.0
    centre_of_mass_mm: np.ndarray = None
    inertia_kgmm2: np.ndarray = None
    end_masses_kg: tuple = (0.0, 0.0)

    @property
    def total_mass_kg(self) -> float:
        return self.mass_kg + sum(self.end_masses_kg)


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def parse_inertia(fld, hardpoints: dict, default_centre: str | None = None) -> MassProperties:
    """Parse an ``inertia`` block (a :class:`~virtual_kc.model.yamlio.Field`) into MassProperties."""
    fld.mapping("a mapping with mass_kg, centre_of_mass and optionally inertia_kgmm2")
    fld.check_keys(INERTIA_KEYS, ("mass_kg", "centre_of_mass"))
    m = fld.get("mass_kg").number("a mass in kg (positive)", positive=True, max_abs=MAX_MASS_kg)
    cf = fld.get("centre_of_mass")
    if isinstance(cf.value, str):
        n = cf.value
        if n not in hardpoints:
            names = ", ".join(sorted(hardpoints)[:12])
            raise cf.error(f"the unknown hardpoint {n!r}", f"a hardpoint name defined in the file ({names}) "
                                                            "or [x, y, z] in mm")
        c = np.asarray(hardpoints[n], float)
    else:
        c = np.array(cf.vector(3, "a hardpoint name or [x, y, z] in mm, three finite numbers", max_abs=1e4))
    J = np.zeros((3, 3))
    if fld.has("inertia_kgmm2"):
        J = _parse_tensor(fld.get("inertia_kgmm2"))
    return MassProperties(m, _frozen(c), _frozen(J))


def parse_end_masses(fld) -> tuple:
    expected = "two non-negative masses in kg [at end 1, at end 2]"
    items = fld.list(expected)
    if len(items) != 2:
        raise fld.error(f"a list of {len(items)} items", expected)
    return tuple(it.number(expected, nonnegative=True, max_abs=MAX_MASS_kg) for it in items)


def _parse_tensor(tf) -> np.ndarray:
    tf.mapping("a mapping {xx, yy, zz[, xy, xz, yz]} or {principal: [I1, I2, I3], axes_deg: [a, b, c]} in kg*mm^2")
    if tf.has("principal"):
        tf.check_keys(("principal", "axes_deg"), ("principal",))
        p = tf.get("principal").vector(3, "three principal moments in kg*mm^2", max_abs=MAX_INERTIA_kgmm2)
        ang = tf.get("axes_deg", [0, 0, 0]).vector(3, "three X1Z2Y3 angles of the principal axes in deg",
                                                   max_abs=360.0)
        R = matrix_from_angles_deg(ang)
        J = R @ np.diag(p) @ R.T
        diag = np.array(p)
    else:
        tf.check_keys(("xx", "yy", "zz", "xy", "xz", "yz"), ("xx", "yy", "zz"))
        g = {k: tf.get(k, 0.0).number("an inertia tensor entry in kg*mm^2", max_abs=MAX_INERTIA_kgmm2)
             for k in ("xx", "yy", "zz", "xy", "xz", "yz")}
        J = np.array([[g["xx"], g["xy"], g["xz"]], [g["xy"], g["yy"], g["yz"]], [g["xz"], g["yz"], g["zz"]]])
        diag = None
    w = np.linalg.eigvalsh(J) if diag is None else diag
    scale = max(float(np.abs(w).max()), 1e-300)
    if w.min() < -1e-9 * scale:
        raise tf.error(f"a tensor with a negative principal moment ({w.min():.6g} kg*mm^2)",
                       "a positive semi-definite inertia tensor (principal moments >= 0)")
    a, b, c = sorted(w)
    if c > a + b + 1e-9 * scale:
        raise tf.error(f"principal moments {a:.6g}, {b:.6g}, {c:.6g} kg*mm^2, the largest above the sum of the "
                       "other two", "the moments of a real body (each principal moment at most the sum of the "
                                    "other two)")
    return J
