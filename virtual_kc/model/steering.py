"""The ``steering:`` block of an axle file: a rack-and-pinion steering system expanded into the
elements the model already has (two bodies, their bushings), see :class:`~.elements.SteeringSystem`
and docs/steering.md.

- ``steering_housing``: the rack housing, on one bushing per ``housing_mounts`` hardpoint to the
  chassis (``housing_stiffness``: a bushing type or an inline six-direction mapping, in the
  vehicle frame; compliant in every direction, as rubber-mounted housings are).
- ``steering_rack``: the rack. Every bushing a corner connects to ``rack`` (the trackrods' inner
  joints) connects to it instead.
- ``steering_gear``: the bushing between them at the ``pinion`` hardpoint, its local frame the
  vehicle frame turned onto the rack axis (``rack: {axis}``): rigid across the rack and in
  rotation, and along the rack the steering gear: the torsion bar (``torsion_bar_Nm_per_deg``)
  and the column (``column_Nm_per_deg``, default rigid) in series, through the pinion
  (``c_factor_mm_per_rev``), plus the power assist (``boost``: the assist force in N on the rack
  against the torsion-bar torque in N*m, default none).

The commanded rack travel (``rack_mm``, or ``swa_deg * c / 360``) is the gear's prescribed
offset: the model's :attr:`~.model.Layout.bushing_shift` is 1 on the gear's axial direction.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .builder import ModelBuilder, frame_along
from .curves import RIGID_ROTATION_Nmm_per_deg, RIGID_TRANSLATION_N_per_mm, add_curves, argument_scaled, \
    linear_curve, mirrored_curve, parse_curve
from .elements import Bushing, GROUND, RACK, SteeringSystem
from .elements import frozen_array
from .rotations import angles_deg
from .yamlio import Field

STEERING_KEYS = ("pinion", "housing_mounts", "housing_stiffness", "c_factor_mm_per_rev", "torsion_bar_Nm_per_deg",
                 "column_Nm_per_deg", "boost", "description")
HOUSING = "steering_housing"
RACK_BODY = "steering_rack"
GEAR = "steering_gear"


def expand_steering(b: ModelBuilder, fld: Field, rack_axis) -> None:
    """Add the steering system of ``fld`` (the ``steering:`` block) to the builder ``b``, after
    every bushing of the file: the rack's bushings move onto the rack body."""
    fld.mapping("a steering system: {pinion, housing_mounts, housing_stiffness, c_factor_mm_per_rev, "
                "torsion_bar_Nm_per_deg}")
    fld.check_keys(STEERING_KEYS, ("pinion", "housing_mounts", "housing_stiffness", "c_factor_mm_per_rev",
                                   "torsion_bar_Nm_per_deg"))
    pinion = b.point(fld.get("pinion"))
    mounts_f = fld.get("housing_mounts")
    mounts = [b.point(it) for it in mounts_f.list("a list of hardpoint names (the housing's mounts on the chassis)",
                                                    min_len=1)]
    if len(set(mounts)) != len(mounts):
        raise mounts_f.error("a hardpoint named twice", "distinct hardpoints, one per housing mount")
    mount_curves = b.curves_of(fld.get("housing_stiffness"))
    c = fld.get("c_factor_mm_per_rev").number("the pinion's c-factor: mm of rack travel per revolution (> 0)",
                                               positive=True, max_abs=1e3)
    k_tb = 1000.0 * fld.get("torsion_bar_Nm_per_deg").number("the torsion bar's rate in N*m/deg (> 0)",
                                                              positive=True, max_abs=1e6)
    k_col = math.inf
    if fld.has("column_Nm_per_deg"):
        k_col = 1000.0 * fld.get("column_Nm_per_deg").number("the column's torsional rate in N*m/deg (> 0)",
                                                              positive=True, max_abs=1e6)
    boost = parse_curve(fld.get("boost"), "N per N*m") if fld.has("boost") else None
    on_rack = [k for k, bu in enumerate(b.bushings) if bu.side_a == RACK]
    if not on_rack:
        raise fld.error("a steering system on a model with no bushing connected to the rack",
                        "trackrods whose inner bushings connect to rack (connects: [rack, <trackrod>])")
    for n in (HOUSING, RACK_BODY):
        b.new_element(fld, n, "steering system body")
    if GEAR in {bu.name for bu in b.bushings}:
        raise fld.error(f"the bushing name {GEAR!r} in use", "no bushing of that name (the steering gear's)")
    R, k_ax = frame_along(rack_axis)
    sigma = 1.0 if float(R[:, k_ax] @ np.asarray(rack_axis, float)) > 0 else -1.0
    system = SteeringSystem(HOUSING, RACK_BODY, tuple(f"steering_mount_{m}" for m in mounts), GEAR, k_ax, sigma, c,
                            k_tb, k_col, boost, pinion)
    hp = b.hardpoints
    b.body_specs[HOUSING] = (list(dict.fromkeys(mounts + [pinion])), pinion, fld)
    b.entity_names.append(HOUSING)
    b.body_specs[RACK_BODY] = ([pinion], pinion, fld)
    b.entity_names.append(RACK_BODY)
    for k in on_rack:
        b.bushings[k] = replace(b.bushings[k], side_a=RACK_BODY)
    eye = frozen_array(np.eye(3))
    for m, name in zip(mounts, system.mount_bushings):
        if name in {bu.name for bu in b.bushings}:
            raise mounts_f.error(f"the bushing name {name!r} in use", "no bushing of that name (a housing mount's)")
        b.add_bushing(Bushing(name, GROUND, HOUSING, m, frozen_array(hp[m]), (0.0, 0.0, 0.0), eye,
                              tuple(mount_curves), "steering"), fld)
    rigid_t = linear_curve(RIGID_TRANSLATION_N_per_mm)
    rigid_r = linear_curve(RIGID_ROTATION_Nmm_per_deg)
    curves = [rigid_t, rigid_t, rigid_t, rigid_r, rigid_r, rigid_r]
    g = gear_curve(system)  # of u along the rack axis; the local axis is sigma times it
    curves[k_ax] = g if sigma > 0 else mirrored_curve(g)
    b.add_bushing(Bushing(GEAR, HOUSING, RACK_BODY, pinion, frozen_array(hp[pinion]), angles_deg(R), frozen_array(R),
                          tuple(curves), "steering"), fld)
    b.steering = system


def gear_curve(s: SteeringSystem):
    """The gear's axial characteristic g(u), u the rack's travel relative to the housing minus the
    commanded travel (mm): ``k_gear u`` plus the assist ``-F_a(-a u)``, ``a = k_series (360 / c) /
    1000`` the torsion-bar torque in N*m per mm of u (the force on the rack is ``-g(u)``)."""
    g = linear_curve(s.gear_rate_N_per_mm)
    if s.boost is None:
        return g
    a = s.series_Nmm_per_deg * s.swa_per_mm() / 1000.0
    return add_curves(g, mirrored_curve(argument_scaled(s.boost, a)))


__all__ = ["expand_steering", "gear_curve", "STEERING_KEYS", "HOUSING", "RACK_BODY", "GEAR"]
