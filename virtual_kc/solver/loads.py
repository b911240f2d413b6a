"""Load cases: what a K&C rig applies to the wheel, in config units (mm, N, N*mm).

A :class:`LoadCase` is the user-facing description; :func:`to_action` turns it into the numeric
:class:`~virtual_kc.model.equations.Action` the residual consumes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.equations import Action

PAD_RATE_N_per_mm = 1.0e6  # wheel-pad actuator: dZ follows its target within F / rate (0.01 mm at 10 kN)


@dataclass(frozen=True)
class PointLoad:
    """A force and a moment applied at a point of a body.

    ``point`` is a hardpoint name or design coordinates [x, y, z] in mm; the point moves with the
    body while the directions of ``force_N`` and ``moment_Nmm`` stay fixed in the vehicle frame.
    """

    body: str
    point: object
    force_N: tuple = (0.0, 0.0, 0.0)
    moment_Nmm: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class LoadCase:
    """Everything applied in one solve.

    - ``loads``: point loads (force-controlled inputs);
    - ``rack_mm``: rack travel along the model's rack axis (default +Y);
    - ``preload_factor``: fraction of the spring preloads applied (1 = as designed; 0 = none);
    - ``wheel_travel_mm``: if set, the contact patch is held at this vertical displacement by a stiff
      wheel-pad actuator (displacement control), as a physical rig's wheel pad does. A number holds
      every wheel of the model at that travel; a mapping ``{wheel name: mm}`` puts a pad under the
      wheels it names only (an axle's wheels, see ``model.wheels``);
    - ``steering_wheel_torque_Nm``: on a model whose steering system is free
      (``model.with_steering_free()``, docs/steering.md), the torque at the free steering wheel: the
      torsion bar's, which pushes the rack with ``SteeringSystem.pinion_force_N`` (a load pair
      between rack and housing at the pinion, along the rack axis).
    """

    loads: tuple = ()
    rack_mm: float = 0.0
    preload_factor: float = 1.0
    wheel_travel_mm: float | dict | None = None
    pad_rate_N_per_mm: float = PAD_RATE_N_per_mm
    name: str = ""
    steering_wheel_torque_Nm: float = 0.0

    @staticmethod
    def at_wheel(model, force_N=(0, 0, 0), moment_Nmm=(0, 0, 0), at: str = "contact_patch", wheel=None,
                 **kw) -> "LoadCase":
        """A load on a wheel carrier at its contact patch (``at='contact_patch'``), its wheel centre
        (``'centre'``), a hardpoint name or [x, y, z] mm. ``wheel``: the wheel's name on an axle
        model (default: the first wheel)."""
        w = model.wheel if wheel is None else model.wheel_named(wheel)
        return LoadCase(loads=(wheel_load(w, force_N, moment_Nmm, at),), **kw)

    @staticmethod
    def zero() -> "LoadCase":
        """Nothing applied, not even the spring preload: the design position is the answer."""
        return LoadCase(preload_factor=0.0)


def wheel_load(wheel, force_N=(0, 0, 0), moment_Nmm=(0, 0, 0), at="contact_patch") -> PointLoad:
    """A :class:`PointLoad` on a wheel's carrier at its contact patch, centre, a hardpoint or [x, y, z] mm."""
    point = {"contact_patch": wheel.contact_patch, "centre": wheel.centre}.get(at, at) if isinstance(at, str) else at
    return PointLoad(wheel.carrier, point, tuple(float(v) for v in force_N), tuple(float(v) for v in moment_Nmm))


def pad_targets(model, load: LoadCase) -> list:
    """``[(wheel, travel mm)]`` of the wheel pads of ``load``, in the model's wheel order."""
    t = load.wheel_travel_mm
    if t is None:
        return []
    if isinstance(t, dict):
        unknown = [n for n in t if n not in {w.name for w in model.wheels}]
        if unknown:
            raise ValueError(f"wheel travel for unknown wheel {unknown[0]!r}; the model has "
                             f"{', '.join(w.name for w in model.wheels)}")
        return [(w, float(t[w.name])) for w in model.wheels if w.name in t]
    return [(w, float(t)) for w in model.wheels]


def to_action(model, load: LoadCase) -> Action:
    L = model.layout
    ent, rel, F, M = [], [], [], []
    loads = load.loads
    st = model.steering
    if st is not None and st.free:  # the free wheel: the pinion's force, on the rack and back on the housing
        f = st.pinion_force_N(float(load.steering_wheel_torque_Nm)) * np.asarray(model.rack_axis, float)
        loads = tuple(loads) + (PointLoad(st.rack, st.pinion, tuple(f)), PointLoad(st.housing, st.pinion, tuple(-f)))
    elif load.steering_wheel_torque_Nm:
        raise ValueError("a steering-wheel torque on a model without a free steering system "
                         "(model.with_steering_free(), docs/steering.md)")
    for pl in loads:
        if pl.body not in L.entity_index:
            raise ValueError(f"load on unknown body {pl.body!r}; the model has {', '.join(L.entity_index)}")
        e = L.entity_index[pl.body]
        p = np.asarray(model.hardpoints[pl.point] if isinstance(pl.point, str) else pl.point, float)
        ent.append(e)
        rel.append(p - L.ref_mm[e])
        F.append(np.asarray(pl.force_N, float))
        M.append(np.asarray(pl.moment_Nmm, float))
    kw = {}
    pads = pad_targets(model, load)
    if pads:
        ents = [L.entity_index[w.carrier] for w, _ in pads]
        kw = dict(act_entity=np.array(ents, int),
                  act_rel_mm=np.array([model.hardpoints[w.contact_patch] - L.ref_mm[e] for (w, _), e in zip(pads, ents)]),
                  act_dir=np.tile([0.0, 0.0, 1.0], (len(pads), 1)),
                  act_rate_N_per_mm=np.array([float(load.pad_rate_N_per_mm) if w.tyre_vertical_rate_N_per_mm is None
                                              else float(w.tyre_vertical_rate_N_per_mm) for w, _ in pads]),
                  act_target_mm=np.array([t for _, t in pads], float))
    return Action(np.array(ent, int), np.array(rel, float).reshape(-1, 3), np.array(F, float).reshape(-1, 3),
                  np.array(M, float).reshape(-1, 3), float(load.rack_mm), float(load.preload_factor), **kw)
