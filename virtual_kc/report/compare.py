"""``virtual-kc compare``: runs and measured tests side by side, as a correlation engineer reads them.

Each source is a run folder (``results.csv`` and ``summary.json``) or a measured test (with its
channel map). :func:`compare` gives, against a baseline source (the first, or ``against``):

- **gradients**: every gradient the sources report, one row per gradient and wheel, one value
  per source, and each source's difference from the baseline, absolute and in % (a measured
  test's gradients are fitted to its samples by the same fits as a run's, see
  :meth:`~virtual_kc.measurement.MeasuredTest.gradients`);
- **channels**: per wheel channel (toe, camber, side view angle, dX, dY, dZ), the nRMSE of each
  source against the baseline, ``RMS(source - baseline) / (max - min of the baseline)``, at the
  baseline's samples. Sources on the same input path (a measured test and its ``run --measured``)
  are compared sample by sample; otherwise each loading branch (driving input rising) and
  unloading branch (falling) is interpolated on the same branch of the baseline, so a loop is
  compared with a loop. A channel a measured test zeroed at a sample is zeroed at the same sample
  (or, on another path, at the same driving input) in every source.

:func:`write_compare` writes ``gradients.csv``, ``channels.csv``, one PNG per plot in ``plots/``
and ``report.html``. Pure functions of the sources' files: no solve, no ROS.
"""
from __future__ import annotations

import csv
import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..kc.sequence import input_spec, split_input
from ..measurement.measured import directions, driving_input

PLOT_CHANNELS = ("dToe_deg", "dCamber_deg", "dSWA_deg", "dX_mm", "dY_mm", "dZ_mm")
_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f")


@dataclass
class Source:
    """One compared source: its label, kind ("run" or "measured"), rows (strings, results.csv
    style), gradient values by key, the wheels (prefix, side) and the channel zeros."""

    label: str
    kind: str
    path: str
    rows: list
    gradients: dict
    gradient_units: dict
    wheels: tuple
    model: str = ""
    zero: dict = field(default_factory=dict)
    dropped: dict = field(default_factory=dict)
    driving_input: str = ""

    def column(self, name) -> np.ndarray | None:
        if not self.rows or name not in self.rows[0]:
            return None
        return np.array([float(r[name]) if r.get(name, "") != "" else math.nan for r in self.rows])


def driving_input_of(rows, inputs) -> str:
    """The input a run sweeps: of ``inputs`` (the sequence's), the one
    :func:`~virtual_kc.measurement.measured.driving_input` picks, as for a measured test."""
    cols = {k: np.array([float(r[k]) for r in rows if r.get(k, "") != ""])
            for k in inputs if input_spec(k) is not None and k in rows[0]}
    if not cols:
        raise ValueError("no input column in the rows")
    return driving_input(cols)


def run_source(path, label=None) -> Source:
    """A run folder (``results.csv`` and ``summary.json``) as a compare source."""
    from ..kc.rows import read_csv
    p = Path(path)
    if not (p / "results.csv").is_file() or not (p / "summary.json").is_file():
        raise ConfigError(str(p), None, "<folder>", "a folder without results.csv and summary.json",
                          "a run folder (virtual-kc run or rig) or a measured test file")
    rows = [r for r in read_csv(p / "results.csv") if r.get("converged") == "true"]
    if not rows:
        raise ConfigError(str(p / "results.csv"), None, "<rows>", "no converged step", "a run with converged steps")
    summary = json.loads((p / "summary.json").read_text())
    grads, units = {}, {}
    for k, g in (summary.get("gradients") or {}).items():
        grads[k] = g.get("value")
        units[k] = g.get("unit", "")
    model = summary.get("model") or {}
    if model.get("wheels"):
        wheels = tuple((w["name"], w["side"]) for w in model["wheels"])
    else:
        wheels = (("", model.get("side", "left")),)
    seq = (summary.get("sequence") or {}).get("name", "")
    return Source(label or p.name, "run", str(p), rows, grads, units, wheels,
                  model=f"{model.get('name', '')} ({seq})",
                  driving_input=driving_input_of(rows, (summary.get("sequence") or {}).get("inputs") or ()))


def measured_source(path, channel_map=None, label=None, sides=None) -> Source:
    """A measured test (and its channel map) as a compare source, its gradients fitted to it;
    ``sides``: the wheel sides of a file in virtual_kc's own names (see ``load_measured``)."""
    from ..measurement import load_measured
    mt = load_measured(path, channel_map, sides=sides)
    g = mt.gradients()
    return Source(label or Path(path).name, "measured", str(path), mt.rows(),
                  {k: v.get("value") for k, v in g.items()}, {k: v.get("unit", "") for k, v in g.items()},
                  tuple((w.name, w.side) for w in mt.wheels), model="measured", zero=dict(mt.zero),
                  dropped=dict(mt.dropped), driving_input=mt.driving_input)


def load_sources(args, channel_map=None) -> list:
    """Command-line sources: each a run folder, else a measured test file (read with
    ``channel_map``; one in virtual_kc's own names takes its wheels' sides from the first run)."""
    runs = {a: run_source(a) for a in args if Path(a).is_dir()}
    sides = dict(next(iter(runs.values())).wheels) if runs else None
    return [runs[a] if a in runs else measured_source(a, channel_map, sides=None if channel_map else sides)
            for a in args]


# ------------------------------------------------------------------------------------------------
# the comparison
# ------------------------------------------------------------------------------------------------
@dataclass
class Comparison:
    sources: list
    baseline: int
    gradient_rows: list  # dicts: gradient, wheel, unit, per source value, per other source diff and %
    channel_rows: list  # dicts: wheel, channel, per other source nRMSE
    curves: dict  # (wheel prefix, channel) -> [(label, x, y, directions) per source]
    driving: str  # the driving input's base name


def compare(sources, against: int = 0) -> Comparison:
    """Compare ``sources`` (:class:`Source`) against ``sources[against]`` (module docstring)."""
    if len(sources) < 2:
        raise ValueError("compare needs at least two sources")
    if not 0 <= against < len(sources):
        raise ValueError(f"--against {against + 1}: there are {len(sources)} sources")
    bases = {split_input(s.driving_input)[1] for s in sources}
    if len(bases) > 1:
        raise ValueError("the sources drive different inputs ("
                         + ", ".join(f"{s.label}: {s.driving_input}" for s in sources) + "): compare the same test")
    seen = {}
    for s in sources:  # labels name the columns: make them distinct
        n = seen[s.label] = seen.get(s.label, 0) + 1
        if n > 1:
            s.label = f"{s.label} ({n})"
    base = sources[against]
    # gradients: union of keys, in the baseline's order first
    keys = list(dict.fromkeys([k for s in [base] + sources for k in s.gradients]))
    grows = []
    known = {w for s in sources for w, _ in s.wheels if w}
    for key in keys:
        head = key.split(".", 1)[0]
        wheel, name = key.split(".", 1) if "." in key and head in known else ("", key)
        unit = next((s.gradient_units.get(key) for s in sources if s.gradient_units.get(key)), "")
        row = {"gradient": name, "wheel": wheel, "unit": unit}
        b = base.gradients.get(key)
        for s in sources:
            row[s.label] = s.gradients.get(key)
        for i, s in enumerate(sources):
            if i == against:
                continue
            v = s.gradients.get(key)
            d = (v - b) if (v is not None and b is not None) else None
            row[f"{s.label} - {base.label}"] = d
            row[f"{s.label} vs {base.label} %"] = (100.0 * d / abs(b)) if (d is not None and b) else None
        grows.append(row)
    # channels
    prefixes = [w for w, _ in base.wheels] or [""]
    crows, curves = [], {}
    for w in prefixes:
        p = f"{w}." if w else ""
        drive = _driving_for(base, w)
        for ch in PLOT_CHANNELS:
            name = p + ch
            if base.column(name) is None:
                continue
            entry = []
            data = {}
            for s in sources:
                x = s.column(_driving_for(s, w))
                y = s.column(name)
                if x is None or y is None:
                    continue
                data[s.label] = (x, y, _directions(x))
            zero = next((s.zero.get(name) for s in sources if s.zero.get(name) is not None), None)
            zsrc = next((s for s in sources if s.zero.get(name) is not None), None)
            if zero is not None:
                xz = data[zsrc.label][0][zero]
                for lab, (x, y, d) in list(data.items()):
                    k = zero if len(x) == len(data[zsrc.label][0]) else int(np.argmin(np.abs(x - xz)))
                    data[lab] = (x, y - y[k], d)
            for s in sources:
                if s.label in data:
                    x, y, d = data[s.label]
                    entry.append((s.label, x, y, d))
            curves[(w, ch)] = entry
            if base.label not in data:
                continue
            bx, by, bd = data[base.label]
            row = {"wheel": w, "channel": ch, "driving_input": drive, "baseline": base.label,
                   "baseline_range": float(np.ptp(by))}
            for i, s in enumerate(sources):
                if i == against or s.label not in data:
                    continue
                row[s.label] = nrmse(bx, by, bd, *data[s.label])
            crows.append(row)
    return Comparison(list(sources), against, grows, crows, curves, split_input(base.driving_input)[1])


def _driving_for(s: Source, wheel: str) -> str:
    """The column of the driving input for ``wheel``'s plots (its own, else the unprefixed one)."""
    b = split_input(s.driving_input)[1]
    if wheel and s.rows and f"{wheel}.{b}" in s.rows[0]:
        return f"{wheel}.{b}"
    return s.driving_input


def _directions(x) -> list:
    """:func:`~virtual_kc.measurement.measured.directions`, the first sample on the branch it starts."""
    out = directions(x)
    if len(out) > 1 and out[0] == "step":
        out[0] = out[1]
    return out


def nrmse(bx, by, bd, x, y, d) -> float | None:
    """nRMSE of (x, y) against the baseline (bx, by): sample by sample on the same path, else per
    branch by interpolation at the baseline's abscissae (module docstring); None when the baseline
    does not vary or no sample can be compared."""
    rng = float(np.ptp(by))
    if not rng > 0.0:
        return None
    same = len(x) == len(bx) and np.allclose(x, bx, rtol=0.0, atol=1e-9 * max(1.0, float(np.abs(bx).max())))
    if same:
        diff = y - by
    else:
        diff = []
        for direction in ("up", "down"):
            mine = [k for k, dd in enumerate(d) if dd == direction]
            theirs = [k for k, dd in enumerate(bd) if dd == direction]
            if len(mine) < 2 or not theirs:
                continue
            order = np.argsort(x[mine], kind="stable")
            xs, ys = x[mine][order], y[mine][order]
            for k in theirs:
                if xs[0] <= bx[k] <= xs[-1]:
                    diff.append(float(np.interp(bx[k], xs, ys)) - by[k])
        diff = np.asarray(diff)
    if not len(diff):
        return None
    return float(math.sqrt(float(np.mean(np.square(diff)))) / rng)


# ------------------------------------------------------------------------------------------------
# output
# ------------------------------------------------------------------------------------------------
def _cell(v) -> str:
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else repr(float(v)) \
        if isinstance(v, (int, float)) else str(v)


def write_compare(cmp: Comparison, out_dir, *, plots: bool = True) -> dict:
    """Write ``gradients.csv``, ``channels.csv``, ``plots/*.png`` and ``report.html`` in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    labels = [s.label for s in cmp.sources]
    base = cmp.sources[cmp.baseline]
    others = [s for i, s in enumerate(cmp.sources) if i != cmp.baseline]
    gcols = ["gradient", "wheel", "unit"] + labels + [c for s in others for c in
                                                      (f"{s.label} - {base.label}", f"{s.label} vs {base.label} %")]
    files["gradients.csv"] = _write_csv(out / "gradients.csv", gcols, cmp.gradient_rows)
    ccols = ["wheel", "channel", "driving_input", "baseline", "baseline_range"] + [s.label for s in others]
    files["channels.csv"] = _write_csv(out / "channels.csv", ccols, cmp.channel_rows)
    pngs = _plots(cmp, out / "plots") if plots else []
    files["plots"] = [str(p) for p in pngs]
    (out / "report.html").write_text(_html(cmp, pngs, out))
    files["report.html"] = str(out / "report.html")
    return files


def _write_csv(path: Path, cols, rows) -> str:
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in cols])
    return str(path)


_AXIS_LABEL = {"Fy_N": "Fy (N)", "Fy_wc_N": "Fy at WC (N)", "Fx_N": "Fx (N)", "Fx_wc_N": "Fx at WC (N)",
               "Mz_Nm": "Mz (N*m)", "rack_mm": "rack travel (mm)", "wheel_travel_mm": "wheel travel (mm)"}


def _plots(cmp: Comparison, folder: Path) -> list:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for (w, ch), entry in cmp.curves.items():
        if not entry:
            continue
        fig = Figure(figsize=(8, 5), dpi=200)
        ax = fig.add_subplot(1, 1, 1)
        for i, (lab, x, y, d) in enumerate(entry):
            src = next(s for s in cmp.sources if s.label == lab)
            style = dict(marker="o", ms=2.5, lw=0.8, ls="none") if src.kind == "measured" else dict(lw=1.6)
            ax.plot(x, y, color=_COLOURS[i % len(_COLOURS)], label=lab, **style)
        ax.set_xlabel(_AXIS_LABEL.get(cmp.driving, cmp.driving))
        ax.set_ylabel(ch)
        ax.set_title(f"{w + ': ' if w else ''}{ch} against {cmp.driving}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        fig.tight_layout()
        p = folder / f"{(w + '.') if w else ''}{ch}.png"
        FigureCanvasAgg(fig).print_png(str(p))
        out.append(p)
    return out


def _fmt(v, digits=5) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{digits}g}"


def _html(cmp: Comparison, pngs, out: Path) -> str:
    base = cmp.sources[cmp.baseline]
    others = [s for i, s in enumerate(cmp.sources) if i != cmp.baseline]
    h = ["<!doctype html><html><head><meta charset='utf-8'><title>virtual_kc compare</title><style>"
         "body{font-family:system-ui,sans-serif;margin:2em;max-width:1400px;color:#222}"
         "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;"
         "font-size:13px;text-align:right}th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}"
         "img{max-width:100%;width:900px;display:block;margin:1em 0}</style></head><body>",
         f"<h1>Comparison against {html.escape(base.label)}</h1>",
         "<h2>Sources</h2><table><tr><th>#</th><th>label</th><th>kind</th><th>file</th><th>model (sequence)</th>"
         "<th>samples</th><th>driving input</th><th>dropped samples</th></tr>"]
    for i, s in enumerate(cmp.sources):
        dropped = ", ".join(f"{n} {why}" for why, n in s.dropped.items()) or "0"
        h.append(f"<tr><td>{i + 1}{' (baseline)' if i == cmp.baseline else ''}</td><td>{html.escape(s.label)}</td>"
                 f"<td>{s.kind}</td><td>{html.escape(s.path)}</td><td>{html.escape(s.model)}</td>"
                 f"<td>{len(s.rows)}</td><td>{html.escape(s.driving_input)}</td><td>{html.escape(dropped)}</td></tr>")
    h.append("</table><h2>Gradients</h2><table><tr><th>gradient</th><th>wheel</th><th>unit</th>"
             + "".join(f"<th>{html.escape(s.label)}</th>" for s in cmp.sources)
             + "".join(f"<th>{html.escape(s.label)} − baseline</th><th>%</th>" for s in others) + "</tr>")
    for r in cmp.gradient_rows:
        h.append(f"<tr><td>{html.escape(r['gradient'])}</td><td>{html.escape(r['wheel'])}</td>"
                 f"<td>{html.escape(r['unit'])}</td>"
                 + "".join(f"<td>{_fmt(r.get(s.label))}</td>" for s in cmp.sources)
                 + "".join(f"<td>{_fmt(r.get(f'{s.label} - {base.label}'))}</td>"
                           f"<td>{_fmt(r.get(f'{s.label} vs {base.label} %'), 3)}</td>" for s in others) + "</tr>")
    h.append("</table><p>A measured test's gradients are fitted to its samples by the same least-squares fits "
             "(windows, signs) as a run's (docs/correlation.md).</p>")
    h.append("<h2>Channels: nRMSE against the baseline</h2><p>RMS of the difference over the baseline's range, "
             "at the baseline's samples; loading and unloading branches compared branch by branch.</p>"
             "<table><tr><th>wheel</th><th>channel</th><th>baseline range</th>"
             + "".join(f"<th>{html.escape(s.label)}</th>" for s in others) + "</tr>")
    for r in cmp.channel_rows:
        h.append(f"<tr><td>{html.escape(r['wheel'] or '–')}</td><td>{r['channel']}</td>"
                 f"<td>{_fmt(r['baseline_range'])}</td>"
                 + "".join(f"<td>{_fmt(None if r.get(s.label) is None else 100 * r[s.label], 3)} %</td>"
                           for s in others) + "</tr>")
    h.append("</table><h2>Plots</h2><p>Measured samples as points, runs as lines, in rig order (a loop shows "
             "as a loop).</p>")
    for p in pngs:
        h.append(f"<img src='{html.escape(str(p.relative_to(out)))}' alt='{html.escape(p.stem)}'>")
    h.append("</body></html>")
    return "\n".join(h)


__all__ = ["Source", "Comparison", "compare", "write_compare", "run_source", "measured_source", "load_sources",
           "nrmse", "driving_input_of", "PLOT_CHANNELS"]
