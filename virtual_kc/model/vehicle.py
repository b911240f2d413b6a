"""The optional ``vehicle:`` block of a model file: the vehicle data that anti-dive, anti-lift and
anti-squat need (they compare the suspension's side-view geometry with the vehicle's pitch
load transfer, which a single corner cannot know).

Units are the config's (mm). Fields::

    vehicle:
      wheelbase_mm: 2700          # front to rear axle, mm (> 0)
      cg_height_mm: 550           # centre-of-mass height above the ground, mm (> 0)
      brake_front_fraction: 0.7   # share of the total braking force on the front axle, 0..1
      brakes: outboard            # outboard (caliper on the wheel carrier) | inboard (on the chassis)
      drive_front_fraction: 0.0   # share of the traction force on the front axle: 0 rear drive,
                                  # 1 front drive, between: all-wheel drive

Whether a wheel is on the front or the rear axle follows from its contact patch: the frame's
origin is the front axle centre, so a wheel whose contact patch lies ahead of ``-wheelbase/2``
is a front wheel. Drive torque is always taken as reacted by the chassis (independent suspension,
inboard differential, half shafts), so traction acts on the wheel carrier at the wheel centre.
"""
from __future__ import annotations

from dataclasses import dataclass

VEHICLE_KEYS = ("wheelbase_mm", "cg_height_mm", "brake_front_fraction", "brakes", "drive_front_fraction",
                "description")


@dataclass(frozen=True)
class VehicleData:
    wheelbase_mm: float
    cg_height_mm: float
    brake_front_fraction: float
    brakes: str  # "outboard" or "inboard"
    drive_front_fraction: float

    def is_front(self, contact_patch_x_mm: float) -> bool:
        """True for a wheel on the front axle (contact patch ahead of mid-wheelbase)."""
        return contact_patch_x_mm > -0.5 * self.wheelbase_mm


def parse_vehicle(fld) -> VehicleData:
    """The ``vehicle:`` block (a :class:`~virtual_kc.model.yamlio.Field`), validated."""
    fld.mapping("a mapping with the fields " + ", ".join(VEHICLE_KEYS[:-1]))
    fld.check_keys(VEHICLE_KEYS, ("wheelbase_mm", "cg_height_mm", "brake_front_fraction"))
    wb = fld.get("wheelbase_mm").number("a positive wheelbase in mm", positive=True, max_abs=2.0e4)
    h = fld.get("cg_height_mm").number("a positive centre-of-mass height in mm", positive=True, max_abs=1.0e4)
    fractions = []
    for key in ("brake_front_fraction", "drive_front_fraction"):
        f = fld.get(key, 0.0)
        v = f.number("a fraction between 0 and 1", nonnegative=True)
        if v > 1.0:
            raise f.error(f"the fraction {v!r}", "a fraction between 0 and 1 (0.7 means 70 % on the front axle)")
        fractions.append(v)
    brakes = fld.get("brakes", "outboard").text("outboard or inboard", choices=("outboard", "inboard"))
    return VehicleData(float(wb), float(h), fractions[0], brakes, fractions[1])


__all__ = ["VehicleData", "parse_vehicle", "VEHICLE_KEYS"]
