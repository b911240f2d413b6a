"""Channel maps: a rig vendor's column names, scales, signs and zeros onto virtual_kc's channels.

A map is a YAML file (``docs/correlation.md``; the bundled example is
``examples/correlation/spmm_map.yaml``)::

    name: spmm_style
    drives: Fy_N                       # optional: the input that drives the test
    time: {name: Times}                # optional: time (s) and sample number columns
    sample: {name: SampleNo}
    inputs:                            # inputs of the whole model (rack travel)
      rack_mm: {name: SteeringRackTravelmm}
    wheels:                            # one entry per wheel; a single corner writes `wheel:`
      front_left:
        side: left
        columns:
          Fy_N:     {name: FrontLHwheelForceYN, outward: true}
          dToe_deg: {name: FrontLHwheeltoeindeg, zero: first}

Per column: ``name`` (the vendor's column, required), ``scale`` (default 1) and ``sign`` (+1 or
-1, default +1): virtual_kc's value is ``sign * scale * vendor value``; ``outward: true`` for a
lateral quantity (``dY_mm``, ``Fy_N``, ``Fy_wc_N``) that the rig reports positive outward on each
side (virtual_kc's are positive along +Y: the right wheel's is turned over); ``zero``: ``none``
(default: the rig zeroed at set-up), ``first`` (the value at the first sample is subtracted), or
``{sample: N}`` (the value at sample N, counted from 1, is subtracted).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError
from ..model.yamlio import Field, document_line, load_yaml
from ..kc.sequence import input_spec

TOP_KEYS = ("name", "description", "drives", "time", "sample", "inputs", "wheel", "wheels", "side")
COLUMN_KEYS = ("name", "scale", "sign", "zero", "outward")
LATERAL = ("dY_mm", "Fy_N", "Fy_wc_N")


@dataclass(frozen=True)
class ColumnMap:
    """One virtual_kc column (``channel``, with its wheel prefix) from one vendor column."""

    channel: str
    source: str
    scale: float = 1.0
    sign: float = 1.0
    zero: object = None  # None, "first" or a 1-based sample number
    outward_side_sign: float = 0.0  # +-1 when the vendor value is positive outward on that side, else 0
    line: int | None = None


@dataclass(frozen=True)
class ChannelMap:
    """A parsed channel map: every mapped column, the wheels and their sides, the driving input."""

    file: str
    name: str
    columns: tuple  # of ColumnMap
    wheels: tuple  # ((wheel name, side), ...); (("", side),) for a single corner
    drives: str | None = None
    time: str | None = None
    sample: str | None = None


def load_channel_map(path) -> ChannelMap:
    """Read and check a channel map (see the module docstring)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(p), None, "<file>", "no such channel map", "a channel map YAML file (docs/correlation.md)")
    data, text = load_yaml(p)
    root = Field(data, str(p), document_line(data, text), "")
    root.mapping("a channel map: a mapping with wheel or wheels")
    root.check_keys(TOP_KEYS)
    if root.has("wheel") == root.has("wheels"):
        raise root.error("both wheel and wheels" if root.has("wheel") else "neither wheel nor wheels",
                         "wheel (a single corner) or wheels (an axle: one entry per wheel)")
    columns, wheels = [], []
    if root.has("wheel"):
        wf = root.get("wheel").mapping("a mapping with columns (and side)")
        wf.check_keys(("side", "columns"), ("columns",))
        side = wf.get("side", root.get("side", "left").value).text("left or right", choices=("left", "right"))
        wheels.append(("", side))
        columns += _columns(wf.get("columns"), "", side)
    else:
        for wn, wf in root.get("wheels").mapping("a mapping of wheel names to {side, columns}").items():
            wf.mapping("a mapping with side and columns")
            wf.check_keys(("side", "columns"), ("side", "columns"))
            if not str(wn).isidentifier():
                raise wf.error(f"the wheel name {wn!r}", "an identifier (letters, digits, _), e.g. front_left")
            side = wf.get("side").text("left or right", choices=("left", "right"))
            wheels.append((str(wn), side))
            columns += _columns(wf.get("columns"), f"{wn}.", side)
    if root.has("inputs"):
        for k, cf in root.get("inputs").mapping("a mapping of model inputs (rack_mm) to columns").items():
            spec = input_spec(str(k))
            if spec is None or spec.kind != "rack":
                raise cf.error(f"the input {k!r}", "rack_mm (wheel inputs go under their wheel's columns)")
            columns.append(_column(cf, str(k), 0.0))
    drives = None
    if root.has("drives"):
        df = root.get("drives")
        drives = df.text("the input that drives the test, e.g. Fy_N or front_left.Fy_N")
        if input_spec(drives) is None:
            raise df.error(f"the name {drives!r}", "an input of virtual_kc (Fx_N ... Mz_Nm, rack_mm, wheel_travel_mm)")
        mapped = {c.channel for c in columns}
        if drives not in mapped and not any(c.endswith("." + drives) for c in mapped):
            raise df.error(f"the input {drives!r}, which the map does not map", "an input the map maps")
    time = root.get("time").mapping("{name: column}").get("name").text("a column name") if root.has("time") else None
    sample = (root.get("sample").mapping("{name: column}").get("name").text("a column name")
              if root.has("sample") else None)
    seen = {}
    for c in columns:
        if c.channel in seen:
            raise ConfigError(str(p), c.line, c.channel, "the channel twice", "each virtual_kc channel mapped once")
        seen[c.channel] = c
    return ChannelMap(str(p), str(root.get("name", p.stem).value), tuple(columns), tuple(wheels), drives, time, sample)


def _columns(cf: Field, prefix: str, side: str) -> list:
    out = []
    s = 1.0 if side == "left" else -1.0
    for k, f in cf.mapping("a mapping of virtual_kc channels (dToe_deg, Fy_N, ...) to {name, ...}").items():
        k = str(k)
        if "." in k:
            raise f.error(f"the channel {k!r}", "a channel without a wheel prefix (the wheel's entry gives it)")
        out.append(_column(f, prefix + k, s))
    return out


def _column(f: Field, channel: str, side_sign: float) -> ColumnMap:
    if isinstance(f.value, str):
        return ColumnMap(channel, f.text("a column name"), line=f.line)
    f.mapping("a vendor column name or {name, scale, sign, zero, outward}")
    f.check_keys(COLUMN_KEYS, ("name",))
    name = f.get("name").text("the vendor's column name")
    scale = f.get("scale", 1.0).number("a non-zero scale factor", max_abs=1e9)
    if scale == 0.0:
        raise f.get("scale").error("the scale 0", "a non-zero scale factor")
    sign_f = f.get("sign", 1)
    sign = sign_f.number("+1 or -1")
    if sign not in (1.0, -1.0):
        raise sign_f.error(f"the sign {sign!r}", "+1 or -1")
    zero = None
    if f.has("zero"):
        zf = f.get("zero")
        if isinstance(zf.value, str):
            z = zf.text("none, first or {sample: N}", choices=("none", "first"))
            zero = None if z == "none" else "first"
        else:
            zf.mapping("none, first or {sample: N}")
            zf.check_keys(("sample",), ("sample",))
            zero = zf.get("sample").integer("a sample number (from 1)", minimum=1)
    outward = 0.0
    if f.has("outward"):
        of = f.get("outward")
        if of.boolean("true or false (the rig reports it positive outward)"):
            base = channel.split(".", 1)[-1]
            if base not in LATERAL:
                raise of.error(f"outward on {base}", "outward only on a lateral quantity (" + ", ".join(LATERAL) + ")")
            outward = side_sign
    return ColumnMap(channel, name, float(scale), float(sign), zero, outward, f.line)


__all__ = ["ChannelMap", "ColumnMap", "load_channel_map", "LATERAL"]
