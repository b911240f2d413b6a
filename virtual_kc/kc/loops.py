"""Hysteresis loops as rigs report them, per gradient of a sequence that goes up and down.

For every gradient a sequence reports (:mod:`.gradients`: a channel against a regressor, driven
by an input), the rows of a run at the gradient's fixed inputs split into **branches**: the
outgoing sweep (``direction`` ``up``) and the return sweep (``down``); a ``repeat`` phase gives
one such pair per cycle. Of the last complete cycle (the steady loop) the summary reports:

- ``branch_slopes``: each branch's own least-squares slope over the gradient's window, in the
  gradient's unit (``up``, ``down``);
- ``mid_loop_gradient``: the mean of the two, as rigs fit it (the loop's centre line);
- ``width``: the return branch minus the outgoing branch of ``channel_sign * channel`` at the
  driving input's base value (linear interpolation along the input within each branch), in the
  channel's unit, e.g. toe 0.03 deg at Fy = 0;
- for a force against a displacement (channel in N, regressor in mm, e.g. the wheel pad's force
  against the wheel-centre travel ``dZ_mm``): ``friction_force_N``, half the force difference of
  the two branches at design height (regressor 0, interpolated along the regressor), and
  ``energy_per_cycle_J``, the loop's area (the closed integral of the force over the
  displacement: the energy dissipated per cycle);
- for a displacement against a force (a compliance: channel one of :data:`DISPLACEMENTS`,
  regressor in N, e.g. the lateral compliance, ``dTrack_mm`` against ``Fy_N``), the same two from the axes swapped: ``friction_force_N``, half the
  force difference of the two branches at the loop's mid displacement (the mean of the branches'
  channel at the driving input's base value), the force by which the rig must go past the other
  branch to move the wheel there; ``energy_per_cycle_J``, the loop's area in (displacement, force),
  as a magnitude (the work of the rig's force over that displacement in one cycle: at the contact
  patch, ``dTrack_cp_mm``, the energy the suspension dissipates; at the wheel centre the rig's figure
  of the same loop).

Like the gradients these are pure functions of the CSV rows and the run metadata, so
``summary.json`` can be rebuilt from any log of the rows. docs/hysteresis.md defines them.
"""
from __future__ import annotations

import math

from ..analysis.line_fit import linear_fit


DISPLACEMENTS = ("dX_mm", "dY_mm", "dZ_mm", "dTrack_mm", "dTrack_cp_mm")  # a compliance loop's channels


def loop_specs(gradient_specs, sequence) -> list:
    """The loops of a run: one per (non-grouped) gradient spec, when some phase of ``sequence``
    goes up and down (``up_down``) or repeats."""
    if not any(ph.up_down or ph.repeat > 1 for ph in sequence.phases):
        return []
    out = []
    for g in gradient_specs:
        if g.get("by") or g.get("times"):
            continue
        force = g["channel"].endswith("_N") and g["regressor"].endswith("_mm")
        displacement = (g["channel"].rsplit(".", 1)[-1] in DISPLACEMENTS and g["regressor"].endswith("_N"))
        out.append({"key": g["key"], "input": g["input"], "channel": g["channel"], "regressor": g["regressor"],
                    "channel_sign": g["channel_sign"], "regressor_sign": g["regressor_sign"], "scale": g["scale"],
                    "unit": g["unit"], "window": g["window"], "fixed": g["fixed"], "force_displacement": force,
                    "displacement_force": displacement})
    return out


def _at_fixed(r, fixed) -> bool:
    for n, v in fixed.items():
        if n in r and abs(float(r[n]) - v) > 1e-9 * max(1.0, abs(v)):
            return False
    return True


def _interp(points, at):
    """Linear interpolation of (x, y) points (in path order) at x = ``at``; None outside."""
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        lo, hi = min(x0, x1), max(x0, x1)
        if lo <= at <= hi:
            if x1 == x0:
                return y0
            return y0 + (y1 - y0) * (at - x0) / (x1 - x0)
    if len(points) == 1 and points[0][0] == at:
        return points[0][1]
    return None


class LoopBuilder:
    """Collects, per loop spec, the (direction, input, regressor, channel) of each converged row;
    :meth:`result` evaluates the metrics. Memory: four floats per row and loop."""

    def __init__(self, specs):
        self.specs = list(specs)
        self.rows = [[] for _ in self.specs]

    def add(self, r: dict) -> None:
        d = r.get("direction")
        if d not in ("up", "down"):
            return
        for spec, acc in zip(self.specs, self.rows):
            if spec["channel"] not in r or spec["regressor"] not in r or not _at_fixed(r, spec["fixed"]):
                continue
            acc.append((d, float(r[spec["input"]]), spec["regressor_sign"] * float(r[spec["regressor"]]),
                        spec["channel_sign"] * float(r[spec["channel"]])))

    def result(self) -> dict:
        return {spec["key"]: _metrics(spec, rows) for spec, rows in zip(self.specs, self.rows)}


def _cycles(rows):
    """(up rows, down rows) of each complete cycle: runs of one direction, an up run followed by
    a down run (the first point of a return run is the previous run's end: prepended)."""
    runs = []
    for row in rows:
        if runs and runs[-1][0] == row[0]:
            runs[-1][1].append(row)
        else:
            runs.append((row[0], [row]))
    out = []
    for (d0, a), (d1, b) in zip(runs, runs[1:]):
        if d0 == "up" and d1 == "down":
            out.append((a, [a[-1]] + b))
    return out


def _metrics(spec, rows) -> dict:
    cyc = _cycles(rows)
    base = {"unit": spec["unit"], "channel": spec["channel"], "input": spec["input"], "regressor": spec["regressor"],
            "cycles": len(cyc)}
    if not cyc:
        return {**base, "status": "no complete up and down cycle in the rows"}
    up, down = cyc[-1]
    w = spec["window"]
    tol = 1e-9 * max(1.0, abs(w["half_width"]))
    slopes = {}
    for name, br in (("up", up), ("down", down)):
        sel = [(x, y) for _, i, x, y in br if w["from"] - tol <= i <= w["to"] + tol]
        if len({x for x, _ in sel}) >= 2 and all(math.isfinite(v) for p in sel for v in p):
            slopes[name] = linear_fit([x for x, _ in sel], [y for _, y in sel])["slope"] * spec["scale"]
        else:
            slopes[name] = None
    mid = None if None in slopes.values() else 0.5 * (slopes["up"] + slopes["down"])
    centre = w["centre"]
    yu = _interp([(i, y) for _, i, _, y in up], centre)
    yd = _interp([(i, y) for _, i, _, y in down], centre)
    width = None if yu is None or yd is None else yd - yu
    out = {**base, "branch_slopes": slopes, "mid_loop_gradient": mid, "width": width,
           "width_at": {spec["input"]: centre}, "status": "ok" if mid is not None and width is not None else
           "incomplete: a branch does not reach the base value or has too few points in the window"}
    swapped = spec.get("displacement_force", False)  # a compliance: the displacement is the channel
    if spec["force_displacement"] or swapped:
        def branch(rows):  # (displacement, force) along the branch
            return [(y, x) if swapped else (x, y) for _, _, x, y in rows]

        # the force difference at design height, or at a compliance loop's mid displacement
        at = 0.0 if not swapped else (None if width is None else 0.5 * (yu + yd))
        fu = None if at is None else _interp(branch(up), at)
        fd = None if at is None else _interp(branch(down), at)
        out["friction_force_N"] = None if fu is None or fd is None else 0.5 * abs(fu - fd)
        pts = branch(up) + branch(down)[1:]
        area = 0.0
        for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]):  # closed: the last point back to the first
            area += 0.5 * (y0 + y1) * (x1 - x0)
        # N*mm -> J; a compliance loop's sign is its channel's sign convention: the magnitude
        out["energy_per_cycle_J"] = (abs(area) if swapped else area) * 1e-3
    return out


def loop_lines(summary) -> list:
    """The loops of a summary as the lines ``virtual-kc run`` and the rig print (none without)."""
    out = []
    for key, e in sorted((summary.get("loops") or {}).items()):
        if e.get("status") != "ok":
            out.append(f"loop {key}: - ({e.get('status')})")
            continue
        unit = e["channel"].rsplit("_", 1)[-1]
        line = (f"loop {key}: mid-loop {e['mid_loop_gradient']:.4g} {e['unit']}, width {e['width']:.4g} {unit} "
                f"at {', '.join(f'{k} = {v:g}' for k, v in e['width_at'].items())}")
        if e.get("friction_force_N") is not None:
            line += f", friction force {e['friction_force_N']:.4g} N, {e['energy_per_cycle_J']:.4g} J per cycle"
        out.append(line)
    return out


__all__ = ["DISPLACEMENTS", "loop_specs", "LoopBuilder", "loop_lines"]
