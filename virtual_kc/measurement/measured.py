"""A measured K&C test: samples in rig order, in virtual_kc's names and units.

:func:`load_measured` reads a table (:mod:`.tables`), maps it (:mod:`.channel_map`, or the
file's own columns when they already carry virtual_kc's names), zeroes what the map says, and
checks it: every problem is one line naming the file, the column and the sample. The result, a
:class:`MeasuredTest`, is also a test sequence (:meth:`MeasuredTest.sequence`): the rig's own
input path, sample by sample and warm-started, so that a loop is re-run as a loop.

Names and units (config units): inputs ``Fx_N Fy_N Fz_N`` (N), ``Fx_wc_N ...`` (N at the wheel
centre), ``Mx_Nm My_Nm Mz_Nm`` (N*m), ``rack_mm``, ``wheel_travel_mm`` (mm), on an axle with the
wheel's prefix (``front_left.Fy_N``); channels ``dX_mm dY_mm dZ_mm dCamber_deg dSWA_deg
dToe_deg``, ``pad_force_N`` and any other channel virtual_kc reports, prefixed likewise; and
optionally ``time_s`` and ``sample``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..kc.sequence import INPUTS, input_spec, split_input
from ..kc.sequence_file import sequence_from_text
from .channel_map import ChannelMap, load_channel_map
from .tables import read_table

UNIT_SUFFIXES = ("_mm", "_deg", "_N", "_Nm", "_Nmm", "_s", "_pct", "_Hz", "_N_per_mm", "_mm_per_N", "_deg_per_N",
                 "_Nm_per_deg")
META_COLUMNS = ("time_s", "sample")
INPUT_SCALE = {"force": 1000.0, "moment": 100.0, "rack": 10.0, "steer": 100.0, "steer_torque": 10.0, "travel": 10.0, "preload": 1.0}
"""A typical excursion of each input kind (N, N*m, mm, mm): how the driving input is told apart
from the held ones when the map does not name it."""
REPORTS_BY_INPUT = {"Fy_N": "lateral", "Fy_wc_N": "lateral", "Fx_N": "longitudinal_braking",
                    "Fx_wc_N": "longitudinal_traction", "Mz_Nm": "aligning_torque", "rack_mm": "steer",
                    "wheel_travel_mm": "bounce"}
"""The bundled sequence whose gradients a measured test driven by each input reports."""


@dataclass(frozen=True)
class WheelSide:
    """A wheel of a measured test: its name ("" on a single corner) and side."""

    name: str
    side: str

    @property
    def side_sign(self) -> int:
        return 1 if self.side == "left" else -1


@dataclass(frozen=True, eq=False)
class MeasuredTest:
    """One measured test in virtual_kc's names and config units (module docstring).

    ``inputs`` and ``channels``: name -> float64 array over the samples, in rig order; ``zero``:
    channel -> the 0-based sample it was zeroed at (a comparison zeroes a model's channel at the
    same sample); ``driving_input``: the input the test sweeps; ``wheels``: the wheels and sides
    the map gives (or the column prefixes suggest); ``dropped``: samples left out on purpose,
    with the reason."""

    file: str
    name: str
    inputs: dict
    channels: dict
    zero: dict
    driving_input: str
    wheels: tuple
    time_s: np.ndarray | None = None
    sample: np.ndarray | None = None
    map_file: str | None = None
    dropped: dict = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return len(next(iter(self.inputs.values())))

    @property
    def is_axle(self) -> bool:
        return any(w.name for w in self.wheels)

    def directions(self) -> list:
        """Per sample, the branch of the driving input: :func:`directions`."""
        return directions(self.inputs[self.driving_input])

    def rows(self) -> list:
        """The samples as rows like ``results.csv``'s (strings, ``converged`` true), so that the
        gradients are fitted to them exactly as to a run's rows."""
        names = list(self.inputs) + list(self.channels)
        cols = [self.inputs.get(n, self.channels.get(n)) for n in names]
        dirs = self.directions()
        out = []
        for k in range(self.n_samples):
            r = {"step": str(k), "label": self.label(k), "phase": "measured", "direction": dirs[k]}
            r.update((n, repr(float(c[k]))) for n, c in zip(names, cols))
            r["converged"] = "true"
            out.append(r)
        return out

    def label(self, k: int) -> str:
        """The step label of sample ``k`` (0-based) in the re-run: ``sample/<rig sample number>``."""
        return f"sample/{int(self.sample[k]) if self.sample is not None else k + 1}"

    def sequence(self, reports=None):
        """This test as a test sequence: one step per sample, in rig order, each warm-started from
        the previous one; ``reports``: gradient names (default: those of the bundled sequence
        of the driving input, :data:`REPORTS_BY_INPUT`). Its gradients hold nothing fixed but the
        window of the driving input (a rig holds the other inputs only nearly constant)."""
        if reports is None:
            reports = _default_reports(self.driving_input)
        lines = [f"name: {_yaml_name(self.name)}",
                 f"description: measured test {Path(self.file).name}, re-run along its own input path",
                 "reports: [" + ", ".join(reports) + "]", "phases:", "  - name: measured", "    steps:"]
        names = list(self.inputs)
        cols = [self.inputs[n] for n in names]
        for k in range(self.n_samples):
            body = ", ".join(f"{n}: {float(c[k])!r}" for n, c in zip(names, cols))
            lines.append(f"      - {{label: '{self.label(k)}', {body}}}")
        seq = sequence_from_text("\n".join(lines) + "\n", str(Path(self.file).with_suffix(".sequence.yaml")))
        return replace(seq, measured=True)

    def gradient_specs(self, reports=None) -> list:
        """The resolved gradients (:func:`virtual_kc.kc.gradients.resolve_all`) of this test's
        sequence on its wheels: what a run of :meth:`sequence` reports, and how."""
        from ..kc.gradients import resolve_all
        seq = self.sequence(reports)
        layout = _WheelLayout(self.wheels)
        return [g for r in seq.reports for g in resolve_all(r, seq, layout)]

    def gradients(self, reports=None) -> dict:
        """The gradients fitted to the samples (key -> the fit, as in summary.json): the same
        least-squares fits, windows and signs as a run of :meth:`sequence` gets."""
        from ..kc.gradients import fit_all
        return fit_all(self.gradient_specs(reports), self.rows())

    def window(self, start: int = 0, stop: int | None = None) -> "MeasuredTest":
        """The samples ``start`` to ``stop`` (0-based, stop excluded), the rest counted as dropped."""
        stop = self.n_samples if stop is None else stop
        sl = slice(start, stop)
        dropped = dict(self.dropped)
        n_out = self.n_samples - len(range(*sl.indices(self.n_samples)))
        if n_out:
            dropped["outside the window"] = dropped.get("outside the window", 0) + n_out
        zero = {k: (None if z is None else z - start) for k, z in self.zero.items()}
        return replace(self, inputs={k: v[sl] for k, v in self.inputs.items()},
                       channels={k: v[sl] for k, v in self.channels.items()}, zero=zero,
                       time_s=None if self.time_s is None else self.time_s[sl],
                       sample=None if self.sample is None else self.sample[sl], dropped=dropped)


def driving_input(inputs: dict) -> str:
    """Of ``inputs`` ({name: values over the samples}), the one a test sweeps: the largest
    excursion for its kind (:data:`INPUT_SCALE`), the first of equals."""
    return max(inputs, key=lambda k: float(np.ptp(inputs[k])) / INPUT_SCALE[input_spec(k).kind]
               if len(inputs[k]) else 0.0)


def directions(x) -> list:
    """Per sample of a driving input ``x``: "up" while it rises, "down" while it falls (a reversal
    belongs to the branch it ends), "step" for the first sample and where it stays put from the
    start (a hold keeps the branch it is on)."""
    out, last = ["step"], "step"
    for k in range(1, len(x)):
        d = x[k] - x[k - 1]
        last = "up" if d > 0 else "down" if d < 0 else last
        out.append(last)
    return out


class _WheelLayout:
    """The wheels of a measured test in the shape gradient resolution asks of a model."""

    anti_roll_bars = ()

    def __init__(self, wheels):
        self.wheels = tuple(wheels)
        self.is_axle = len(self.wheels) > 1 or any(w.name for w in self.wheels)
        self.side_sign = self.wheels[0].side_sign

    def channel_prefix(self, w) -> str:
        return f"{w.name}." if self.is_axle else ""

    def wheels_addressed(self, selector: str) -> tuple:
        hit = tuple(w for w in self.wheels if w.name == selector)
        return hit or tuple(w for w in self.wheels if w.side == selector)


def _yaml_name(s: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in s) or "measured"


def _default_reports(driving: str) -> list:
    from ..kc.sequence_file import load_sequence
    base = split_input(driving)[1]
    seq = load_sequence(REPORTS_BY_INPUT.get(base, "lateral"))
    names = [r.name for r in seq.reports]
    # only the gradients that the driving input drives (the bundled sequence may sweep others too)
    from ..kc.gradients import CATALOGUE
    return [n for n in dict.fromkeys(names) if base in CATALOGUE[n].inputs and CATALOGUE[n].scope == "wheel"]


def load_measured(path, channel_map=None, *, name: str | None = None, sides: dict | None = None) -> MeasuredTest:
    """Read, map, zero and check a measured test (module docstring). ``channel_map``: a path, a
    :class:`~.channel_map.ChannelMap`, or None for a file in virtual_kc's own names; ``sides``:
    {wheel prefix ("" for a single corner): "left" | "right"} for a file in virtual_kc's names
    (default: left, or the side a prefix names, e.g. front_right); a map gives its own."""
    file = str(path)
    cols = read_table(path)
    cmap = load_channel_map(channel_map) if isinstance(channel_map, (str, Path)) else channel_map
    n = len(next(iter(cols.values())))
    if cmap is None:
        values, zero, wheels, drives, time, sample = _native(file, cols)
        if sides:
            wheels = tuple(WheelSide(w.name, sides.get(w.name, w.side)) for w in wheels)
    else:
        values, zero, wheels, drives, time, sample = _mapped(file, cols, cmap, n)
    inputs = {k: v for k, v in values.items() if input_spec(k) is not None}
    channels = {k: v for k, v in values.items() if k not in inputs}
    for w in wheels:  # the outward track change and the wheelbase change, as a run reports them
        p = f"{w.name}." if w.name else ""
        if p + "dY_mm" in channels and p + "dTrack_mm" not in channels:
            channels[p + "dTrack_mm"] = w.side_sign * channels[p + "dY_mm"]
            zero[p + "dTrack_mm"] = zero.get(p + "dY_mm")
        if p + "dX_mm" in channels and p + "dWheelbase_mm" not in channels:
            channels[p + "dWheelbase_mm"] = channels[p + "dX_mm"]
            zero[p + "dWheelbase_mm"] = zero.get(p + "dX_mm")
    if not inputs:
        raise ConfigError(file, None, "<columns>", "no input column",
                          "the inputs the rig applied (" + ", ".join(INPUTS) + "), prefixed by the wheel on an axle")
    for k, v in list(inputs.items()) + list(channels.items()):
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise ConfigError(file, None, _source(cmap, k), f"a {'NaN' if np.isnan(v[bad[0]]) else 'infinite'} value "
                              f"at sample {bad[0] + 1}", "a finite number in every sample")
    if time is not None:
        back = np.flatnonzero(np.diff(time) < 0)
        if back.size:
            raise ConfigError(file, None, _source(cmap, "time_s", time_name(cmap)),
                              f"time going backwards at sample {back[0] + 2} ({time[back[0] + 1]!r} s after "
                              f"{time[back[0]]!r} s)", "samples in rig order, time never decreasing")
    if drives is None:
        drives = driving_input(inputs)
    elif drives not in inputs:
        hits = [k for k in inputs if split_input(k)[1] == drives]
        if not hits:
            raise ConfigError(getattr(cmap, "file", file), None, "drives", f"the input {drives!r}, which no column gives",
                              "an input the test applies")
        drives = hits[0]
    if not np.any(inputs[drives] != 0.0):
        raise ConfigError(file, None, _source(cmap, drives), "a driving input that is zero in every sample",
                          f"the values of {drives}, the input that drives the test")
    return MeasuredTest(file, name or Path(file).stem, inputs, channels, zero, drives, wheels,
                        time, None if sample is None else np.asarray(sample, dtype=int),
                        getattr(cmap, "file", None))


def time_name(cmap) -> str:
    return getattr(cmap, "time", None) or "time_s"


def _source(cmap, channel, default=None) -> str:
    """The file's own column name of a virtual_kc channel (for errors)."""
    if cmap is None:
        return default or channel
    for c in cmap.columns:
        if c.channel == channel:
            return f"{c.source} ({channel})"
    return default or channel


def _native(file, cols):
    values, zero = {}, {}
    time = sample = None
    for k, v in cols.items():
        if k == "time_s":
            time = v
            continue
        if k == "sample":
            if not np.all(v == np.round(v)):
                raise ConfigError(file, None, "sample", "a sample number that is not whole", "whole sample numbers")
            sample = v
            continue
        if input_spec(k) is None and not k.endswith(UNIT_SUFFIXES):
            raise ConfigError(file, None, k, "a column with no unit in its name",
                              "virtual_kc's names, the unit in every name (dToe_deg, Fy_N, dX_mm, ...), "
                              "or a channel map (--map) for a vendor's names")
        values[k] = np.asarray(v, dtype=float)
        zero[k] = None
    prefixes = sorted({split_input(k)[0] for k in values if split_input(k)[0]})
    wheels = tuple(WheelSide(p, _side_of(p)) for p in prefixes) or (WheelSide("", "left"),)
    return values, {k: z for k, z in zero.items() if input_spec(k) is None}, wheels, None, time, sample


def _side_of(prefix: str) -> str:
    p = prefix.lower()
    if "right" in p or p in ("fr", "rr") or p.endswith("_r"):
        return "right"
    return "left"


def _mapped(file, cols, cmap: ChannelMap, n: int):
    values, zero = {}, {}
    for c in cmap.columns:
        if c.source not in cols:
            import difflib
            hint = difflib.get_close_matches(c.source, list(cols), n=1)
            raise ConfigError(file, None, c.source, f"no column {c.source!r} (mapped to {c.channel} by {cmap.file})",
                              "the column the map names" + (f" (did you mean {hint[0]!r}?)" if hint else ""))
        v = c.sign * c.scale * np.asarray(cols[c.source], dtype=float)
        if c.outward_side_sign:
            v = c.outward_side_sign * v  # outward positive -> +Y positive
        z = None
        if c.zero == "first":
            z = 0
        elif isinstance(c.zero, int):
            if c.zero > n:
                raise ConfigError(cmap.file, c.line, f"{c.channel}.zero", f"sample {c.zero} of a test of {n} samples",
                                  "a sample of the test")
            z = c.zero - 1
        if z is not None:
            if not math.isfinite(v[z]):
                raise ConfigError(file, None, c.source, f"a non-finite value at sample {z + 1}, the zero", "a finite zero")
            v = v - v[z]
        values[c.channel] = v
        if input_spec(c.channel) is None:
            zero[c.channel] = z
        elif z is not None:
            raise ConfigError(cmap.file, c.line, f"{c.channel}.zero", "a zero on an input",
                              "inputs as the rig applied them (zero only on channels)")
    time = sample = None
    if cmap.time is not None:
        if cmap.time not in cols:
            raise ConfigError(file, None, cmap.time, f"no column {cmap.time!r} (the map's time)", "the time column")
        time = np.asarray(cols[cmap.time], dtype=float)
    if cmap.sample is not None:
        if cmap.sample not in cols:
            raise ConfigError(file, None, cmap.sample, f"no column {cmap.sample!r} (the map's sample)", "the sample column")
        sample = cols[cmap.sample]
    wheels = tuple(WheelSide(w, s) for w, s in cmap.wheels)
    return values, zero, wheels, cmap.drives, time, sample


__all__ = ["MeasuredTest", "WheelSide", "load_measured", "driving_input", "directions", "REPORTS_BY_INPUT",
           "UNIT_SUFFIXES", "INPUT_SCALE"]
