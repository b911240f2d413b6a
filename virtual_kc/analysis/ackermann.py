"""Ackermann of a steered axle, as a K&C rig reports it from a steer sweep.

At the largest rack travel of the run in each direction (the other inputs at their base values),
with the road-wheel steer angles of the two wheels (``<wheel>.dSteer_deg``, ISO 8855, positive to
the left: :mod:`virtual_kc.analysis.metrics`), the inner wheel of the turn is the one on its side:

- ideal (Ackermann) inner angle for the outer one: ``cot(d_inner) = cot(d_outer) - t / L``, t the
  design track at the contact patches and L the wheelbase (the model's ``vehicle:`` block);
- ``ackermann_pct`` = 100 (d_inner - d_outer) / (d_inner,ideal - d_outer): 100 % is Ackermann,
  0 % parallel steer, negative anti-Ackermann;
- ``toe_error_deg`` = d_inner - d_inner,ideal: the inner wheel's steer beyond (positive) or short
  of (negative) the Ackermann angle.

A pure function of the CSV rows and the run metadata, like the gradients, so ``summary.json``
rebuilds from a recording.
"""
from __future__ import annotations

import math


def ackermann_meta(model, sequence) -> dict | None:
    """What :class:`Tracker` needs of the model, or None when it does not apply (not a steered
    axle of one left and one right wheel with vehicle data, or no rack sweep)."""
    if not getattr(model, "is_axle", False) or "rack_mm" not in sequence.inputs or model.vehicle is None:
        return None
    if model.left_right_wheels is None:
        return None
    L, R = model.left_right_wheels
    t = float(model.hardpoints[L.contact_patch][1] - model.hardpoints[R.contact_patch][1])
    fixed = {n: sequence.base_value(n) for n in sequence.inputs if n != "rack_mm"}
    return {"left": L.name, "right": R.name, "track_mm": t, "wheelbase_mm": float(model.vehicle.wheelbase_mm),
            "fixed": fixed}


class Tracker:
    """Fed the CSV rows one at a time; keeps the converged rows of the largest rack travel each way."""

    def __init__(self, spec: dict):
        self.spec = spec
        self.keys = (f"{spec['left']}.dSteer_deg", f"{spec['right']}.dSteer_deg")
        self.extreme = {}  # sign of the rack travel -> (|rack|, rack, steer left, steer right)

    def add(self, r: dict) -> None:
        if r.get("converged") != "true" or "rack_mm" not in r or any(k not in r for k in self.keys):
            return
        for n, v in self.spec["fixed"].items():
            if n in r and abs(float(r[n]) - v) > 1e-9 * max(1.0, abs(v)):
                return
        rack = float(r["rack_mm"])
        if rack == 0.0:
            return
        s = 1 if rack > 0 else -1
        if abs(rack) > self.extreme.get(s, (0.0,))[0]:
            self.extreme[s] = (abs(rack), rack, float(r[self.keys[0]]), float(r[self.keys[1]]))

    def result(self) -> dict:
        out = {"definition": "ackermann_pct = 100 (d_inner - d_outer) / (d_inner_ideal - d_outer), "
                             "cot(d_inner_ideal) = cot(d_outer) - track / wheelbase; toe_error_deg = "
                             "d_inner - d_inner_ideal; steer angles ISO 8855 (dSteer_deg), at the largest "
                             "rack travel each way",
               "track_mm": self.spec["track_mm"], "wheelbase_mm": self.spec["wheelbase_mm"], "turns": []}
        for s in sorted(self.extreme, reverse=True):
            _, rack, dl, dr = self.extreme[s]
            out["turns"].append({"rack_mm": rack, **ackermann(dl, dr, self.spec["track_mm"], self.spec["wheelbase_mm"])})
        return out


def ackermann(steer_left_deg: float, steer_right_deg: float, track_mm: float, wheelbase_mm: float) -> dict:
    """Ackermann % and toe error of one turn from the two road-wheel steer angles (deg, ISO 8855)."""
    mean = 0.5 * (steer_left_deg + steer_right_deg)
    if mean == 0.0:
        return {"turn": "straight", "ackermann_pct": None, "toe_error_deg": None}
    left_turn = mean > 0
    inner, outer = (steer_left_deg, steer_right_deg) if left_turn else (-steer_right_deg, -steer_left_deg)
    ideal = math.degrees(math.atan(1.0 / (1.0 / math.tan(math.radians(outer)) - track_mm / wheelbase_mm)))
    pct = 100.0 * (inner - outer) / (ideal - outer) if ideal != outer else None
    return {"turn": "left" if left_turn else "right", "inner_deg": inner, "outer_deg": outer,
            "ideal_inner_deg": ideal, "ackermann_pct": pct, "toe_error_deg": inner - ideal}


__all__ = ["ackermann", "ackermann_meta", "Tracker"]
