"""Design geometry of a model for drawings (Rerun, the report's 3D view).

Hardpoints are keyed ``"body/point"`` exactly as :attr:`SolveResult.hardpoints_mm` keys the
deformed ones, so a drawing can put the design and any step side by side. Each rigid body is one
closed line strip through its points (a triangle for a wishbone), each spring rod a line from
end 1 to end 2.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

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


def vec3(value: Any, what: str) -> np.ndarray:
    arr = np.array(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: expected 3 finite numbers, got {value!r}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class DesignGeometry:
    """The undeformed geometry the sink draws and exaggerates around (built by the core).

    hardpoints_mm
        Design positions in GRS, mm, keyed ``"body/point"``.
    links
        ``(name, ["body/point", ...])``: each drawn as one line strip through the listed
        hardpoints in order (rigid bodies and spring rods).
    wheel_centre_key
        The hardpoint that is the design wheel centre.
    wheel_radius_mm, wheel_width_mm
        Size of the drawn wheel cylinder.
    spring_rods
        Names of the ``links`` that are spring rods: drawn highlighted; if the step has a
        ``spring_rods[name]`` its axial force labels the rod.
    bushings
        Hardpoint keys at which bushings sit; the StepRecord's ``bushings`` dict is keyed by the
        same strings (a step bushing whose key is not a hardpoint is drawn unexaggerated).
    bushing_design_mm
        Design positions of bushings by bushing name (GRS, mm), for StepRecords whose
        ``bushings`` dict is keyed by bushing name: they are then drawn magnified like the
        hardpoints.
    wheel_rotation_design
        Design wheel-carrier orientation (columns = carrier axes in GRS); ``None`` = identity.
        Only used to exaggerate the wheel's rotation (camber/toe) in the drawing.
    """

    hardpoints_mm: Mapping[str, np.ndarray]
    links: Sequence[tuple[str, Sequence[str]]]
    wheel_centre_key: str
    wheel_radius_mm: float = 320.0
    wheel_width_mm: float = 200.0
    spring_rods: Sequence[str] = ()
    bushings: Sequence[str] = ()
    wheel_rotation_design: np.ndarray | None = field(default=None)
    bushing_design_mm: Mapping[str, np.ndarray] = field(default_factory=dict)
    # an axle's other wheels: the hardpoint keys of their design wheel centres (model order);
    # their design orientation is the identity, like the first wheel's
    other_wheel_centre_keys: Sequence[str] = ()

    def __post_init__(self) -> None:
        hps = {str(k): vec3(v, f"hardpoint {k!r}") for k, v in self.hardpoints_mm.items()}
        links = tuple((str(name), tuple(str(k) for k in keys)) for name, keys in self.links)
        names = [name for name, _ in links]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate link names in {names}")
        for name, keys in links:
            if len(keys) < 2:
                raise ValueError(f"link {name!r} needs at least 2 hardpoints, got {list(keys)}")
            missing = [k for k in keys if k not in hps]
            if missing:
                raise ValueError(f"link {name!r} refers to unknown hardpoints {missing}")
        for key in (self.wheel_centre_key, *self.other_wheel_centre_keys):
            if key not in hps:
                raise ValueError(f"wheel centre key {key!r} is not a hardpoint")
        object.__setattr__(self, "other_wheel_centre_keys", tuple(str(k) for k in self.other_wheel_centre_keys))
        for what in ("wheel_radius_mm", "wheel_width_mm"):
            v = float(getattr(self, what))
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{what} must be a positive finite number, got {v!r}")
            object.__setattr__(self, what, v)
        springs = tuple(str(s) for s in self.spring_rods)
        unknown = [s for s in springs if s not in names]
        if unknown:
            raise ValueError(f"spring_rods {unknown} are not link names")
        bushings = tuple(str(b) for b in self.bushings)
        unknown = [b for b in bushings if b not in hps]
        if unknown:
            raise ValueError(f"bushings {unknown} are not hardpoint keys")
        rot = self.wheel_rotation_design
        if rot is not None:
            rot = np.array(rot, dtype=np.float64)
            if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
                raise ValueError("wheel_rotation_design must be a finite 3x3 matrix")
            rot.setflags(write=False)
        object.__setattr__(self, "hardpoints_mm", hps)
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "spring_rods", springs)
        object.__setattr__(self, "bushings", bushings)
        object.__setattr__(self, "wheel_rotation_design", rot)
        object.__setattr__(self, "bushing_design_mm", {str(k): vec3(v, f"bushing {k!r}")
                                                       for k, v in self.bushing_design_mm.items()})


def design_hardpoints(model) -> dict:
    """Design positions keyed ``"body/point"`` (a point shared by two bodies appears twice)."""
    return {f"{ent.name}/{p}": np.array(model.hardpoints[p], float) for ent in model.entities for p in ent.points}


def design_geometry(model):
    """The :class:`DesignGeometry` of ``model`` (what the Rerun sink draws).

    Bushings are given by name with their design positions (``bushing_design_mm``), the way
    StepRecord keys them, so the sink draws them magnified like the hardpoints.
    """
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
        other_wheel_centre_keys=[f"{o.carrier}/{o.centre}" for o in model.wheels[1:]],
    )




# ------------------------------------------------------------------------------------------------
# The geometry drawing
# ------------------------------------------------------------------------------------------------
def wheel_circle(centre, R, radius, n=48):
    """n points (mm) on the wheel's circle of ``radius`` about ``centre``, in the plane of the columns
    0 and 2 of the wheel frame ``R`` (its X and Z axes)."""
    t = np.linspace(0, 2 * np.pi, n)
    return np.array(centre)[None, :] + radius * (np.cos(t)[:, None] * R[:, 0][None, :] + np.sin(t)[:, None] * R[:, 2][None, :])


__all__ = ["wheel_circle", "DesignGeometry", "design_geometry", "design_hardpoints", "links"]
