"""Design geometry of a model for drawings (Rerun, the report's 3D view).

Hardpoints are keyed ``"body/point"`` exactly as :attr:`SolveResult.hardpoints_mm` keys the
deformed ones, so a drawing can put the design and any step side by side. Each rigid body is one
closed line strip through its points (a triangle for a wishbone), each spring rod a line from
end 1 to end 2.
"""
from __future__ import annotations

import numpy as np


def _tour(keys, pts):
    """A short closed path through the points: nearest neighbour from the first (the reference)."""
    left = list(range(1, len(keys)))
    order = [0]
    while left:
        last = pts[order[-1]]
        j = min(left, key=lambda i: float(np.linalg.norm(pts[i] - last)))
        order.append(j)
        left.remove(j)
    return [keys[i] for i in order]


def links(model) -> list:
    """``(name, [keys])`` per entity: rigid bodies as closed strips, spring rods end 1 -> end 2."""
    out = []
    for ent in model.entities:
        keys = [f"{ent.name}/{p}" for p in ent.points]
        if ent.kind == "spring_rod":
            rod = model.spring_rod(ent.name)
            out.append((ent.name, [f"{ent.name}/{rod.ends[0]}", f"{ent.name}/{rod.ends[1]}"]))
            continue
        pts = [np.asarray(model.hardpoints[p], float) for p in ent.points]
        strip = _tour(keys, pts)
        if len(strip) >= 3:
            strip = strip + [strip[0]]
        if len(strip) >= 2:
            out.append((ent.name, strip))
    return out


def design_hardpoints(model) -> dict:
    """Design positions keyed ``"body/point"`` (a point shared by two bodies appears twice)."""
    return {f"{ent.name}/{p}": np.array(model.hardpoints[p], float) for ent in model.entities for p in ent.points}


def design_geometry(model):
    """The :class:`virtual_kc.sinks.rerun_sink.DesignGeometry` of ``model``.

    Bushings are given by name with their design positions (``bushing_design_mm``), the way
    StepRecord keys them, so the sink draws them magnified like the hardpoints.
    """
    from ..sinks.rerun_sink import DesignGeometry
    w = model.wheel
    return DesignGeometry(
        hardpoints_mm=design_hardpoints(model),
        links=links(model),
        wheel_centre_key=f"{w.carrier}/{w.centre}",
        wheel_radius_mm=float(w.radius_mm),
        wheel_width_mm=float(w.width_mm),
        spring_rods=[s.name for s in model.spring_rods],
        bushings=(),
        bushing_design_mm={b.name: np.array(b.position_mm, float) for b in model.bushings},
        wheel_rotation_design=np.eye(3),
    )


__all__ = ["design_geometry", "design_hardpoints", "links"]
