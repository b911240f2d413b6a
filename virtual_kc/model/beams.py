"""Beams: a linear elastic beam between two bodies (or a body and the chassis), expanded at load
time into the elements the model already has (``beams:``, docs/model_format.md).

A straight prismatic beam of length L with no load between its nodes is, for its two end nodes,
exactly one 6-DOF spring at its **elastic centre** (the midpoint), attached rigidly to both ends,
with a diagonal stiffness in the beam's own frame (x along the axis, y and z the section's
principal axes):

    axial EA/L, torsion GJ/L, bending rotation EI_y/L (about y) and EI_z/L (about z),
    lateral (along y) 1 / (L^3 / (12 EI_z) + L / GA_y), lateral (along z) 1 / (L^3 / (12 EI_y) + L / GA_z)

(Euler-Bernoulli without shear areas, Timoshenko with them; GA = G times the shear area, i.e.
kappa G A). Clamped at one end, it gives the closed forms of a cantilever: under a tip force P,
v = P L^3 / 3EI (+ P L / GA) and theta = P L^2 / 2EI; under a tip moment M, theta = M L / EI and
v = M L^2 / 2EI; in the two-node form, its stiffness is the 12x12 beam matrix
(tests/test_beam.py). The spring is an ordinary bushing of the model (its deflection measured in
a frame carried by side A, exact under large rigid motion), so the solver, the Jacobian and every
analysis treat a beam as they treat any bushing; only the breakdown names it (kind ``beam``).
``elements: n`` cuts the beam into n such segments, joined by massless node bodies on the axis,
for the deformed shape along the beam (the end-to-end stiffness is the same: no load acts between
the nodes).

Limits: linear section (small deformation, any rigid motion); the axis is the shear-centre line
and the centroid is taken on it (no axial-bending coupling of their offset); St Venant torsion
(no warping restraint: raise GJ to an effective value to include it); uniform section per beam
(a beam of several sections is several beams joined by a body).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from .curves import linear_curve
from .elements import frozen_array
from .rotations import angles_deg

BEAM_GROUP = "beam"  # the bushing group of a beam's segments


@dataclass(frozen=True, eq=False)
class Beam:
    """A beam of the model, as the loader expanded it (see the module docstring).

    ``segments`` are the bushings at the segments' midpoints (side A towards end 1), ``nodes`` the
    node bodies between them (``elements - 1`` of them). Section stiffnesses in N and N*mm^2;
    ``GA_y_N`` / ``GA_z_N`` are 0 for Euler-Bernoulli (no shear deformation)."""

    name: str
    side_a: str
    side_b: str
    ends: tuple  # (hardpoint on side A, hardpoint on side B): the axis (shear-centre line)
    segments: tuple  # bushing names, from end 1 to end 2 (side A of each: its end towards its nearer beam end)
    nodes: tuple  # node body names, from end 1 to end 2
    length_mm: float
    EA_N: float
    EI_y_Nmm2: float
    EI_z_Nmm2: float
    GJ_Nmm2: float
    GA_y_N: float = 0.0
    GA_z_N: float = 0.0
    y_axis: tuple = (1.0, 0.0, 0.0)  # the section's y axis at design, a unit vector square to the axis

    def renamed(self, n, el, mirror: bool = False) -> "Beam":
        """The same beam with names mapped (``n`` for its own names, ``el`` for its sides), and
        its section axis mirrored (Y -> -Y) with a mirrored model."""
        y = tuple(float(v) * (-1.0 if mirror and i == 1 else 1.0) + 0.0 for i, v in enumerate(self.y_axis))
        return replace(self, name=n(self.name), side_a=el(self.side_a), side_b=el(self.side_b),
                       ends=tuple(n(e) for e in self.ends), segments=tuple(n(s) for s in self.segments),
                       nodes=tuple(n(s) for s in self.nodes), y_axis=y)

    def section(self) -> dict:
        return {"EA_N": self.EA_N, "EI_y_Nmm2": self.EI_y_Nmm2, "EI_z_Nmm2": self.EI_z_Nmm2,
                "GJ_Nmm2": self.GJ_Nmm2, "GA_y_N": self.GA_y_N, "GA_z_N": self.GA_z_N}


def segment_stiffness(L, EA, EIy, EIz, GJ, GAy=0.0, GAz=0.0) -> np.ndarray:
    """The six diagonal rates of one segment of length ``L`` (mm) at its elastic centre, in the
    beam frame: [axial, lateral y, lateral z] in N/mm, [torsion, bending about y, about z] in N*mm/rad."""
    ky = 1.0 / (L ** 3 / (12.0 * EIz) + (L / GAy if GAy > 0 else 0.0))
    kz = 1.0 / (L ** 3 / (12.0 * EIy) + (L / GAz if GAz > 0 else 0.0))
    return np.array([EA / L, ky, kz, GJ / L, EIy / L, EIz / L])


def nearest_frame(B: np.ndarray):
    """``(R, perm)``: the beam frame ``B`` (columns x along the axis, y, z the section axes) with
    its columns reordered and signed into the proper rotation nearest to the vehicle frame
    (largest trace): column i of R is +-B[:, perm[i]]. The bushing's X1Z2Y3 angles then stay far
    from their 90-degree limit (a beam across the car would sit on it), and a linear diagonal
    stiffness does not see the signs."""
    best = None
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            R = B[:, perm] * np.array(signs)
            if np.linalg.det(R) < 0:
                continue
            tr = float(np.trace(R))
            if best is None or tr > best[0] + 1e-12:
                best = (tr, R, perm)
    return best[1], best[2]


def segments_of(p0, p1, y_axis, sec: dict, n_el: int):
    """The segments of a beam from ``p0`` to ``p1`` (mm) with the section's y axis along
    ``y_axis`` (square to the axis) and the stiffnesses ``sec``: ``(R, angles_deg, curves, nodes,
    mids, kmax)``, the bushing frame and its X1Z2Y3 angles, the six curves of every segment, the
    node and segment-midpoint positions (end 1 to end 2), the largest rate (N/mm or N*mm/deg)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    L = float(np.linalg.norm(p1 - p0))
    ex = (p1 - p0) / L
    ey = np.asarray(y_axis, float)
    Bf = np.column_stack([ex, ey, np.cross(ex, ey)])
    R, perm = nearest_frame(Bf)
    k = segment_stiffness(L / n_el, sec["EA_N"], sec["EI_y_Nmm2"], sec["EI_z_Nmm2"], sec["GJ_Nmm2"], sec["GA_y_N"],
                          sec["GA_z_N"])
    kmax = max(float(k[:3].max()), float(k[3:].max()) * math.pi / 180.0)
    trans = [linear_curve(float(k[perm[i]])) for i in range(3)]
    rot = [linear_curve(float(k[3 + perm[i]]) * math.pi / 180.0) for i in range(3)]  # N*mm/rad -> N*mm/deg
    nodes = [p0 + (i / n_el) * (p1 - p0) for i in range(1, n_el)]
    mids = [p0 + ((j + 0.5) / n_el) * (p1 - p0) for j in range(n_el)]
    return R, angles_deg(R), tuple(trans + rot), nodes, mids, kmax


def moved_beam(beam: Beam, hardpoints: dict):
    """A beam after its end hardpoints moved (a design study's perturbation): ``(beam, points,
    segment updates)``, the beam with its new length, the new positions of its node and midpoint
    hardpoints ({name: xyz}), and {segment name: (position, angles_deg, R, curves)} recomputed from
    its section, the section's y axis kept as square to the new axis as it can be. ValueError for
    ends less than 1 mm apart or a y axis along the new axis."""
    p0, p1 = np.asarray(hardpoints[beam.ends[0]], float), np.asarray(hardpoints[beam.ends[1]], float)
    L = float(np.linalg.norm(p1 - p0))
    if not L >= 1.0:
        raise ValueError(f"beam {beam.name!r} would be {L:.3g} mm long (at least 1 mm)")
    ex = (p1 - p0) / L
    y = np.asarray(beam.y_axis, float)
    y = y - (y @ ex) * ex
    if not np.linalg.norm(y) > 1e-6:
        raise ValueError(f"beam {beam.name!r}: its section's y axis would lie along its new axis")
    y = y / np.linalg.norm(y)
    n_el = len(beam.segments)
    R, ang, curves, nodes, mids, _ = segments_of(p0, p1, y, beam.section(), n_el)
    points = {n: frozen_array(p) for n, p in zip(beam.nodes, nodes)}
    updates = {}
    for seg, mid in zip(beam.segments, mids):
        points[f"{seg}_mid"] = frozen_array(mid)
        updates[seg] = (points[f"{seg}_mid"], ang, frozen_array(R), curves)
    return replace(beam, length_mm=L, y_axis=tuple(float(v) for v in y)), points, updates


__all__ = ["Beam", "BEAM_GROUP", "segment_stiffness", "nearest_frame", "segments_of", "moved_beam"]
