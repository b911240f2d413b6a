"""``modes.rrd``: each mode of a :class:`~virtual_kc.analysis.modes.ModalResult` animated in Rerun (0.41).

One sequence timeline per mode, ``mode_1``, ``mode_2``, ...: on timeline ``mode_<n>`` the frames
0..F-1 are one period of the linearised motion ``x_eq + a sin(2 pi k / F) phi_n`` (small vibrations;
``a`` makes the largest hardpoint motion 5 % of the suspension's size,
:func:`virtual_kc.analysis.modes.mode_motion`). Pick the timeline in the viewer to see that mode.

``suspension/equilibrium/...`` (static, grey): links, hardpoints and wheel at the equilibrium.
``suspension/mode/links``, ``.../hardpoints``, ``.../wheel``: the moving shape (the same entities on
every mode's timeline). ``mode``: a text document per timeline with the frequency and the
description; ``notes``: the table of all modes (static). Vehicle frame (GRS), metres.
"""
from __future__ import annotations

import math
import uuid
from pathlib import Path

import numpy as np
import rerun as rr

from ..analysis.geometry import links, wheel_circle
from ..analysis.modes import mode_motion

_MM = 1e-3
_GREY = (150, 150, 150, 110)
_MODE = (220, 40, 60, 255)
FRAMES = 32


def _shapes(model, hp, centre, R, lk):
    strips = [[np.asarray(hp[k], float) * _MM for k in keys if k in hp] for _, keys in lk]
    pts = np.array([np.asarray(v, float) for v in hp.values()]) * _MM
    wheel = wheel_circle(np.asarray(centre, float), np.asarray(R, float), model.wheel.radius_mm) * _MM
    return strips, pts, wheel


def write_modes_rrd(path, mr, n_modes: int = 6, frames: int = FRAMES) -> Path:
    """Write ``path`` (a .rrd) with the first ``n_modes`` modes of ``mr`` animated; returns the path."""
    path = Path(path)
    model = mr.model
    lk = links(model)
    rec = rr.RecordingStream("virtual_kc", recording_id=str(uuid.uuid4()))
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    rec.save(path)
    try:
        rec.send_recording_name(f"modes of {model.name}")
        rec.log("suspension", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        table = "\n".join(f"| {i + 1} | {mr.frequencies_Hz[i]:.4g} | {mr.descriptions[i]} |"
                          for i in range(mr.n_modes))
        rec.log("notes", rr.TextDocument(
            f"# Modes of {model.name}\n\nOne timeline per mode (`mode_1` ...): pick it to animate that mode.\n\n"
            f"| mode | Hz | description |\n|---|---|---|\n{table}\n", media_type=rr.MediaType.MARKDOWN), static=True)
        r = mr.result
        strips, pts, wheel = _shapes(model, r.hardpoints_mm, r.wheel_centre_mm, r.wheel_rotation, lk)
        rec.log("suspension/equilibrium/links", rr.LineStrips3D(strips, radii=0.002, colors=_GREY), static=True)
        rec.log("suspension/equilibrium/hardpoints", rr.Points3D(pts, radii=0.004, colors=_GREY), static=True)
        rec.log("suspension/equilibrium/wheel", rr.LineStrips3D([wheel], radii=0.0015, colors=_GREY), static=True)
        for i in range(min(n_modes, mr.n_modes)):
            tl = f"mode_{i + 1}"
            mo = mode_motion(mr, i)
            for k in range(frames):
                rec.set_time(tl, sequence=k)
                if k == 0:
                    rec.log("mode", rr.TextDocument(f"mode {i + 1}: {mr.frequencies_Hz[i]:.4g} Hz, "
                                                    f"{mr.descriptions[i]}"))
                strips, pts, wheel = _shapes(model, *mo.at(math.sin(2 * math.pi * k / frames)), lk)
                rec.log("suspension/mode/links", rr.LineStrips3D(strips, radii=0.003, colors=_MODE))
                rec.log("suspension/mode/hardpoints", rr.Points3D(pts, radii=0.005, colors=_MODE))
                rec.log("suspension/mode/wheel", rr.LineStrips3D([wheel], radii=0.002, colors=_MODE))
        rec.flush()
    finally:
        rec.disconnect()
    return path
