"""Synthetic measured tests: what a rig would have measured on a model, with gaussian noise.

For validating a correlation (a fit must give back the parameters of the model that made its
"measurements") and for examples. :func:`synthetic_test` runs a test sequence on a model and keeps
the inputs and the wheel channels of every step, in rig order, each channel with seeded gaussian
noise of the given 1-sigma level; :func:`write_measured_csv` writes it in virtual_kc's names.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .measured import MeasuredTest, WheelSide, driving_input

WHEEL_CHANNELS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")
DEFAULT_NOISE = {"mm": 0.01, "deg": 0.002, "N": 2.0}
"""1-sigma noise by unit: 0.01 mm, 0.002 deg (a good rig's resolution), 2 N (pad force)."""


def synthetic_test(model, sequence, *, noise=DEFAULT_NOISE, seed: int = 0, channels=WHEEL_CHANNELS,
                   name: str | None = None, file: str = "<synthetic>") -> MeasuredTest:
    """The steps of ``sequence`` on ``model`` as a measured test: its inputs exactly, each wheel
    channel (``channels``, per wheel on an axle; plus ``pad_force_N`` in displacement control)
    with gaussian noise of ``noise[unit]`` (``{"mm": 0.01, "deg": 0.002, "N": 2}``; 0 or {} for
    none), seeded by ``seed``. Raises ValueError when a step does not converge."""
    from ..kc.runner import iter_steps
    from ..kc.sequence import Sequence
    from ..kc.sequence_file import load_sequence
    seq = sequence if isinstance(sequence, Sequence) else load_sequence(sequence)
    steps = list(iter_steps(model, seq, compliance=False))
    bad = [s.label for s in steps if not s.converged]
    if bad:
        raise ValueError(f"{seq.name} on {model.name}: steps {bad[:3]} did not converge")
    rng = np.random.default_rng(seed)
    names = []
    for w in model.wheels:
        p = model.channel_prefix(w)
        names += [p + c for c in channels]
        if p + "pad_force_N" in steps[0].channels:
            names.append(p + "pad_force_N")
    inputs = {k: np.array([s.inputs[k] for s in steps]) for k in seq.inputs}
    chans = {}
    for c in names:
        y = np.array([s.channels[c] for s in steps])
        unit = c.rsplit("_", 1)[-1]
        sig = (noise or {}).get(unit, 0.0) if isinstance(noise, dict) else float(noise or 0.0)
        chans[c] = y + rng.normal(0.0, sig, len(y)) if sig else y
    from ..kc.sequence import input_spec
    held = {k: v for k, v in inputs.items() if input_spec(k) is not None}
    drives = driving_input(held)
    wheels = tuple(WheelSide(w.name if model.is_axle else "", w.side) for w in model.wheels)
    return MeasuredTest(file, name or seq.name, held, chans, {c: None for c in chans}, drives, wheels,
                        time_s=np.arange(len(steps), dtype=float), sample=np.arange(1, len(steps) + 1))


def write_measured_csv(test: MeasuredTest, path) -> Path:
    """``test`` as a CSV file in virtual_kc's own names (``time_s``, ``sample``, inputs, channels),
    every value written exactly (``repr``)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    cols = ([("time_s", test.time_s)] if test.time_s is not None else []) + \
           ([("sample", test.sample)] if test.sample is not None else []) + \
           list(test.inputs.items()) + [(k, v) for k, v in test.channels.items()
                                        if not k.endswith(("dTrack_mm", "dWheelbase_mm"))]
    with open(p, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([c for c, _ in cols])
        for k in range(test.n_samples):
            w.writerow([str(int(v[k])) if c == "sample" else repr(float(v[k])) for c, v in cols])
    return p


__all__ = ["synthetic_test", "write_measured_csv", "WHEEL_CHANNELS", "DEFAULT_NOISE"]
