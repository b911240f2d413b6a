"""The axle-level figures a K&C rig report opens with, for an axle of one left and one right wheel.

Each is a gradient of the catalogue (:mod:`virtual_kc.kc.gradients`, scope ``"pair"``) whose
channel is a weighted sum of both wheels' channels (the spec's ``terms``: ``[[channel, weight],
...]``). The slope of a sum is the sum of the slopes, so each figure is fitted, like every other
gradient, from the rows of ``results.csv`` over its window; nothing else is computed.

Signs (docs/axles.md, "Axle figures"): roll ``roll_angle_deg`` positive right side down (ISO 8855
and SAE J670 alike: a positive rotation about the forward X axis), the roll of the body in a
left-hand turn. Steer angle ``dSteer_deg`` is ISO 8855's, positive to the left (SAE J670's steer
angle has the opposite sign: its Z axis points down).

- ``axle_roll_steer`` (deg/deg): the axle's mean road-wheel steer angle per degree of roll,
  **understeer positive**. In a left turn (positive roll, positive cornering force) a front
  axle that steers to the right (negative ISO steer) understeers, a rear axle that steers to the
  left (positive ISO steer, with the front wheels) understeers. So the figure is
  ``-d(mean dSteer)/d roll`` on a front axle and ``+d(mean dSteer)/d roll`` on a rear one.
- ``axle_lateral_steer`` (deg/kN): the same mean steer per kN of lateral force at each contact
  patch (``Fy_N``, parallel: the same force on both wheels, +Y as the cornering force of a left
  turn), understeer positive with the same front/rear sign.
- ``axle_roll_camber_body`` (deg/deg): the mean turn of the wheel planes about X relative to the
  body per degree of roll, positive in the sense of the roll (the top towards the outside of the
  turn): ``0.5 (dCamber_right - dCamber_left)`` per degree (camber top outward positive).
- ``axle_roll_camber_ground`` (deg/deg): the same relative to the ground, which rolls by the roll
  angle relative to the body: ``axle_roll_camber_body + 1``. 0: the wheels stay upright on the
  ground; 1: they lean with the body.
- ``axle_roll_track_change`` (mm/deg): the lateral contact-patch motion per degree of roll,
  ``0.5 (dTrack_cp_right - dTrack_cp_left)`` (outward positive on each wheel): positive when
  the wheel in bump (the right one in positive roll) moves its contact patch outward. The track
  width itself changes only at second order in roll on a mirror-symmetric axle.

Front or rear: from the vehicle data (``vehicle.is_front`` of the contact patches' mean X); a
model without ``vehicle:`` is taken as a front axle (the frame's origin is the front axle centre).
"""
from __future__ import annotations

AXLE_FIGURES = ("axle_roll_steer", "axle_lateral_steer", "axle_roll_camber_body", "axle_roll_camber_ground",
                "axle_roll_track_change")


def axle_position(model) -> str:
    """``"front"`` or ``"rear"``: where the axle of a left and a right wheel sits (module docstring)."""
    L, R = model.left_right_wheels
    if model.vehicle is None:
        return "front"
    x = 0.5 * (float(model.hardpoints[L.contact_patch][0]) + float(model.hardpoints[R.contact_patch][0]))
    return "front" if model.vehicle.is_front(x) else "rear"


def understeer_sign(model) -> float:
    """The factor that makes the mean ISO steer understeer positive: -1 front, +1 rear."""
    return -1.0 if axle_position(model) == "front" else 1.0


def terms(name: str, model) -> list:
    """``[[channel, weight], ...]`` of an axle figure on ``model`` (a left and a right wheel)."""
    L, R = model.left_right_wheels
    pl, pr = model.channel_prefix(L), model.channel_prefix(R)
    if name in ("axle_roll_steer", "axle_lateral_steer"):
        s = 0.5 * understeer_sign(model)
        return [[pl + "dSteer_deg", s], [pr + "dSteer_deg", s]]
    if name == "axle_roll_camber_body":
        return [[pl + "dCamber_deg", -0.5], [pr + "dCamber_deg", 0.5]]
    if name == "axle_roll_camber_ground":
        return [[pl + "dCamber_deg", -0.5], [pr + "dCamber_deg", 0.5], ["roll_angle_deg", 1.0]]
    if name == "axle_roll_track_change":
        return [[pl + "dTrack_cp_mm", -0.5], [pr + "dTrack_cp_mm", 0.5]]
    if name == "steering_compliance":  # the mean ISO steer, positive left (the sense of +Mz)
        return [[pl + "dSteer_deg", 0.5], [pr + "dSteer_deg", 0.5]]
    if name == "steering_lateral_steer":  # the rack's share of axle_lateral_steer, the same sign
        return [["steering.rack_steer_deg", understeer_sign(model)]]
    if name in ("steering_ratio", "rack_lateral_compliance"):
        return []  # one channel of the steering system (its gradient's own)
    raise KeyError(name)


__all__ = ["AXLE_FIGURES", "axle_position", "understeer_sign", "terms"]
