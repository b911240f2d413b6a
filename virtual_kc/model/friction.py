"""Rate-independent friction elements of bushings and spring rods (the config side).

A **Jenkins element** (Jenkins 1962; Iwan 1966 calls one of them a "series element"): a spring of
rate ``k`` in series with a Coulomb slider that slips at ``limit``. It acts **in parallel** with the
element's elastic characteristic, on one deflection direction, and adds a force

    f = k (u - s),   |f| <= limit,

where ``u`` is the deflection and ``s`` the slider's position, a state of the element that
changes only while it slips. A loop of amplitude ``a`` (deflection) is a parallelogram of height
``2 limit`` and area ``4 limit (a - limit / k)``. The solver's side (state, return mapping, the
tangent) is :mod:`virtual_kc.solver.friction`; docs/hysteresis.md states the model, its state and
what the loops mean.

Config (units in the names, as everywhere):

- a bushing: ``friction: {z: {limit_N: 60, rate_N_per_mm: 3000}, rx: {limit_Nmm: 1500,
  rate_Nmm_per_deg: 20000}}`` -- any of the six directions x, y, z (N, N/mm) and rx, ry, rz
  (N*mm, N*mm/deg);
- a spring rod (axially, along its compression ``ua``): ``friction: {limit_N: 100,
  rate_N_per_mm: 2000}``.

**Force-dependent limits** (optional): a ball joint's friction torque grows with the force it
carries, ``limit = limit_Nmm + mu |F| radius_mm`` (``rx``/``ry``/``rz`` with ``mu`` and
``radius_mm``: |F| is the magnitude of the bushing's force); a strut's rod friction grows with its
side load, ``limit = limit_N + mu |F_side|`` (a spring rod with ``mu``: |F_side| is the force its
ends carry across its axis). The solver makes the limits consistent with the step's own forces
(:mod:`virtual_kc.solver.friction`).

A limit of zero, and no ``mu``, is no friction (the element is left out, so the model is today's model).
"""
from __future__ import annotations

from dataclasses import dataclass

from .yamlio import Field

DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")
MAX_LIMIT_N = 1.0e5
MAX_LIMIT_Nmm = 1.0e8
MAX_RATE = 1.0e9
MAX_MU = 10.0
MAX_RADIUS_mm = 1.0e3


@dataclass(frozen=True)
class JenkinsFriction:
    """One Jenkins element: a Coulomb slider of force (or torque) ``limit`` behind a spring of
    ``rate``, on deflection ``direction`` (0..5 of x, y, z, rx, ry, rz; 0 for a spring rod's axial
    compression). Units: N and N/mm for translations, N*mm and N*mm/deg for rotations."""

    direction: int
    limit: float
    rate: float
    mu: float = 0.0  # friction coefficient of a force-dependent limit (0: a constant limit)
    radius_mm: float = 0.0  # a ball joint's radius (a rotation's limit grows by mu |F| radius_mm)

    @property
    def gain(self) -> float:
        """The limit's growth per N of the normal force: ``mu radius_mm`` (N*mm/N) for a
        rotation, ``mu`` (N/N) for a translation or a spring rod's side load."""
        return self.mu * self.radius_mm if self.direction >= 3 else self.mu

    @property
    def slip_deflection(self) -> float:
        """Deflection from sticking at -limit to sticking at +limit: 2 limit / rate (mm or deg)."""
        return 2.0 * self.limit / self.rate


def _element(fld: Field, rotation: bool, direction: int, rod: bool = False) -> JenkinsFriction | None:
    lim_key, rate_key, lim_max = (("limit_Nmm", "rate_Nmm_per_deg", MAX_LIMIT_Nmm) if rotation
                                  else ("limit_N", "rate_N_per_mm", MAX_LIMIT_N))
    fld.mapping(f"a mapping with {lim_key} and {rate_key} (a Jenkins friction element)")
    grows = ("mu", "radius_mm") if rotation else (("mu",) if rod else ())
    fld.check_keys((lim_key, rate_key, "description") + grows, (lim_key, rate_key))
    unit = "N*mm" if rotation else "N"
    limit = fld.get(lim_key).number(f"a non-negative friction limit in {unit}", nonnegative=True, max_abs=lim_max)
    rate = fld.get(rate_key).number(f"a positive pre-slip rate in {unit}/{'deg' if rotation else 'mm'}",
                                    positive=True, max_abs=MAX_RATE)
    mu = fld.get("mu").number("a non-negative friction coefficient", nonnegative=True, max_abs=MAX_MU) \
        if fld.has("mu") else 0.0
    radius = 0.0
    if rotation and (fld.has("mu") or fld.has("radius_mm")):
        if not (fld.has("mu") and fld.has("radius_mm")):
            missing = "radius_mm" if fld.has("mu") else "mu"
            fld.get(missing, expected="mu and radius_mm together: a ball joint's friction torque grows "
                    "by mu * |F| * radius_mm (docs/hysteresis.md)")
        radius = fld.get("radius_mm").number("a positive ball radius in mm", positive=True, max_abs=MAX_RADIUS_mm)
    return JenkinsFriction(direction, limit, rate, mu, radius) if limit > 0 or mu > 0 else None


def parse_bushing_friction(fld: Field) -> tuple:
    """The Jenkins elements of a bushing's ``friction`` field, by direction (zero limits left out)."""
    fld.mapping("a mapping of directions (x, y, z, rx, ry, rz) to Jenkins friction elements")
    fld.check_keys(DIRECTIONS + ("description",))
    out = []
    for d, name in enumerate(DIRECTIONS):
        if fld.has(name):
            el = _element(fld.get(name), d >= 3, d)
            if el is not None:
                out.append(el)
    return tuple(out)


def parse_rod_friction(fld: Field) -> JenkinsFriction | None:
    """The axial Jenkins element of a spring rod's ``friction`` field (None for a zero limit)."""
    return _element(fld, False, 0, rod=True)


__all__ = ["JenkinsFriction", "parse_bushing_friction", "parse_rod_friction"]
