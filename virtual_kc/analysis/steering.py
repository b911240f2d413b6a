"""A steering system's channels that need the geometry metrics (docs/steering.md).

- ``steering.road_wheel_angle_deg``: the axle's mean road-wheel steer angle change, ISO 8855
  (positive to the left), ``0.5 (dSteer_left + dSteer_right)``: the denominator of the overall
  steering ratio.
- ``steering.rack_steer_deg``: the part of it the rack's travel relative to the chassis explains,
  ``G * steering.rack_travel_mm``, with ``G`` the axle's mean road-wheel steer per mm of rack
  travel on centre (:func:`rack_steer_gain`). In a parallel lateral or aligning-torque test it is
  the steering compliance steer (the rack moves, the column twists); in an opposed one the
  trackrods' forces on the rack cancel and it stays near zero.
"""
from __future__ import annotations

import weakref

RACK_PROBE_mm = 0.5  # the commanded rack travel each way that measures G (a central difference)
FREE_PROBE_Nm_per_mm = 0.02  # with a free wheel: the steering-wheel torque per probe mm (0.01 N*m each way)

_GAINS = weakref.WeakKeyDictionary()


def rack_steer_gain(model, solve) -> float:
    """``G`` (deg/mm): the mean road-wheel steer change per mm of the rack's travel relative to the
    chassis, on centre, by a central difference of two solves of ``model`` unloaded (no load, no
    spring preload: the design state) at a commanded rack travel of +-:data:`RACK_PROBE_mm` (cached
    per model); NaN if either does not converge. ``solve``: :func:`virtual_kc.analysis.result.solve`
    (passed in: that module calls this one)."""
    try:
        return _GAINS[model]
    except KeyError:
        pass
    from ..solver.loads import LoadCase
    L, R = model.left_right_wheels
    pl, pr = model.channel_prefix(L), model.channel_prefix(R)
    ends = []
    free = model.steering.free  # the free wheel: a small torque at the wheel moves the rack instead
    for s in (RACK_PROBE_mm, -RACK_PROBE_mm):
        probe = (LoadCase(steering_wheel_torque_Nm=s * FREE_PROBE_Nm_per_mm, preload_factor=0.0) if free else
                 LoadCase(rack_mm=s, preload_factor=0.0))  # the design state, unloaded
        res = solve(model, probe)
        if not res.converged:
            _GAINS[model] = float("nan")
            return _GAINS[model]
        g = res.geometry
        ends.append((0.5 * (g[pl + "dSteer_deg"] + g[pr + "dSteer_deg"]), res.kc_channels["steering.rack_travel_mm"]))
    (a1, s1), (a2, s2) = ends
    _GAINS[model] = float((a1 - a2) / (s1 - s2))
    return _GAINS[model]


def steering_geometry_channels(result, geometry: dict, tail: dict, solve) -> dict:
    """The two channels of the module docstring for a solved state of an axle with a steering system."""
    m = result.model
    L, R = m.left_right_wheels
    mean = 0.5 * (geometry[m.channel_prefix(L) + "dSteer_deg"] + geometry[m.channel_prefix(R) + "dSteer_deg"])
    return {"steering.road_wheel_angle_deg": float(mean),
            "steering.rack_steer_deg": float(rack_steer_gain(m, solve) * tail["steering.rack_travel_mm"])}


__all__ = ["rack_steer_gain", "steering_geometry_channels", "RACK_PROBE_mm"]
