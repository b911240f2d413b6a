"""Plots and the self-contained HTML report of a run, built from the CSV rows and the run metadata.

:func:`write_plots` draws, per phase, every wheel channel against the swept input (loading
``up`` and unloading ``down`` told apart) with each fitted gradient drawn on its channel's panel
over its fit window (value, unit and R² in the panel's legend), bar charts for explicit load
cases and, for a phase swept over a grid (``for_each`` times a sweep, e.g. the paper's Section
6), the channel families, the fitted gradients per group and heat maps of camber, track and the
local track compliance with its zero contour. A gradient that no panel shows (its input swept in
no plotted phase) gets a panel of its own in ``gradients.png``. :func:`write_report` writes
``report.html``: the model and its hardpoints, the sequence, the gradient table, the plots
(base64 PNG) and a drawing of the design and the deformed geometry at the peak load
(:func:`draw_geometry_png`: deflections magnified, the factor in the title).

The plots need a few numbers per step, not the rows: :class:`PlotData` keeps them as float arrays
(about 100 bytes a step), so a long run is plotted in flat memory. matplotlib is imported only
when plotting (Agg canvas, no pyplot), figures are drawn at 150 dpi (at least 1650 px wide)
without ``tight_layout``. An axle's roll phase is drawn against the roll angle; a channel that is
zero in every step says so on its panel; the legend sits under the panels, the title names the
model; an axle's steer sweep adds its Ackermann curve (inner against outer steer, with the ideal).

:class:`ReportSink` is the last sink of a run: on close it streams ``results.csv`` once into a
:class:`~virtual_kc.kc.rows.SummaryBuilder` and a :class:`PlotData`, then writes ``summary.json``
(first, atomically), the plots and the report.
"""
from __future__ import annotations

import base64
import html
import io
import math
import re
from array import array
from pathlib import Path

import numpy as np

from ..sinks.side_process import SideProcessError
from ..analysis.geometry import design_hardpoints, links
from .loops_report import loop_plot, loops_table
from ..kc.rows import SummaryBuilder, iter_csv, parse, row_of, write_summary, write_text_parts

MAIN = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg", "dTrack_mm", "dWheelbase_mm")
# Geometry metrics (virtual_kc.analysis.metrics) plotted against the swept input, in a figure of their own;
# the spring motion ratios ("<rod>.motion_ratio") join them.
GEOMETRY = ("caster_deg", "kingpin_inclination_deg", "scrub_radius_mm", "caster_trail_mm", "kingpin_offset_wc_mm",
            "roll_centre_height_mm", "fv_swing_arm_mm", "fv_ic_height_mm", "sv_swing_arm_mm", "sv_ic_height_mm",
            "anti_dive_pct", "anti_lift_pct", "anti_squat_pct", "dTrack_cp_mm", "dSteer_deg")
DIRECTIONS = ("up", "down", "hold", "step")
_STYLE = {"up": dict(ls="-", marker="o", ms=3), "down": dict(ls="--", marker="v", ms=3),
          "hold": dict(ls="none", marker="x", ms=5), "step": dict(ls="-", marker="o", ms=3)}
_DIR_TEXT = {"up": "loading (up)", "down": "unloading (down)", "hold": "hold", "step": "steps"}
DPI = 150  # 11-inch figures: 1650 px wide
FIT_COLOUR = "crimson"
WHEEL_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:brown")  # an axle's wheels, overlaid
MAX_MARKERS = 40  # per line: a 10,000-step sweep keeps a readable line, not a wall of markers


def _mpl():
    """(Figure, FigureCanvasAgg), imported on first use: only a run that plots pays for matplotlib."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    return Figure, FigureCanvasAgg


def _plt():
    """matplotlib.pyplot with the Agg backend (kept for callers; the report itself does not use pyplot)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.@=-]+", "_", name)


def _f(r, k):
    try:
        return float(r[k])
    except (KeyError, ValueError, TypeError):
        return math.nan


def _force_channel(keys):
    keys = list(keys)
    if "pad_force_N" in keys:
        return "pad_force_N"
    for k in keys:
        if k.endswith(".force_N") and not k.startswith("C_"):
            return k
    return None


# ------------------------------------------------------------------------------------------------
# What the plots need, compactly
# ------------------------------------------------------------------------------------------------
class PlotData:
    """The numbers the plots of a run need, kept as float arrays, fed one CSV row at a time.

    Only converged rows are kept (the plots show nothing else): their phase, direction, the
    sequence's inputs, the wheel channels, the force channel and the gradients' channels and
    regressors, and the labels of explicit load cases (bar charts). Nothing else of a row.
    """

    def __init__(self, meta: dict):
        seq = meta.get("sequence") or {}
        self.meta = meta
        self.phases = [ph["name"] for ph in seq.get("phases", [])]
        self._phase_no = {n: i for i, n in enumerate(self.phases)}
        self._labelled = {ph["name"] for ph in seq.get("phases", []) if ph.get("explicit") and not ph.get("for_each")}
        mod = meta.get("model") or {}
        # an axle: every wheel's channels (left and right overlaid), the roll and bar channels
        self.wheels = [w["name"] for w in mod.get("wheels", [])]
        axle = [f"{w}.{c}" for c in MAIN + ("pad_force_N",) + GEOMETRY for w in self.wheels]
        if self.wheels:
            axle += ["roll_angle_deg", "roll_moment_Nm"] + [f"{b}.{c}" for b in mod.get("anti_roll_bars", [])
                                                            for c in ("twist_deg", "torque_Nm")]
        self._wanted = list(dict.fromkeys(
            list(seq.get("inputs", [])) + list(MAIN) + list(GEOMETRY) + axle
            + [k for spec in meta.get("gradients", []) for k in (spec["input"], spec["regressor"], spec["channel"],
                                                               *spec["by"])]))
        self.names = None  # columns kept, fixed by the first row
        self.force = None
        self._cols = {}
        self._phase = array("h")
        self._dir = array("b")
        self._labels = {}  # row number -> label, explicit load-case phases only
        self.n = 0

    def add(self, r: dict) -> None:
        if r.get("converged") != "true":
            return
        if self.names is None:
            self.force = _force_channel(r.keys())
            names = self._wanted + ([self.force] if self.force and self.force not in self._wanted else [])
            self.names = [k for k in names if k in r] + [k for k in r if k.endswith(".motion_ratio")
                                                         and k not in names]
            self._cols = {k: array("d") for k in self.names}
        ph = r.get("phase")
        self._phase.append(self._phase_no.get(ph, -1))
        d = r.get("direction")
        self._dir.append(DIRECTIONS.index(d) if d in DIRECTIONS else -1)
        if ph in self._labelled:
            self._labels[self.n] = r.get("label", "")
        for k, a in self._cols.items():
            v = r.get(k, "")
            try:
                a.append(parse(v))
            except ValueError:
                a.append(math.nan)
        self.n += 1

    @classmethod
    def from_rows(cls, rows, meta):
        d = cls(meta)
        for r in rows:
            d.add(r)
        return d

    def has(self, k) -> bool:
        return k in self._cols

    def col(self, k, idx=None) -> np.ndarray:
        """Column ``k`` of the kept rows (a copy: the arrays keep growing while a run is fed in)."""
        a = self._cols.get(k)
        v = np.array(a, dtype=float) if a is not None else np.full(self.n, np.nan)
        return v if idx is None else v[idx]

    def rows_of(self, phase=None, direction=None) -> np.ndarray:
        """Indices of the kept rows of a phase (and direction)."""
        m = np.ones(self.n, bool)
        if phase is not None:
            m &= np.array(self._phase, dtype=np.int16) == self._phase_no.get(phase, -2)
        if direction is not None:
            m &= np.array(self._dir, dtype=np.int8) == DIRECTIONS.index(direction)
        return np.flatnonzero(m)

    def label(self, i) -> str:
        return self._labels.get(int(i), str(i))


def _window_rows(data, spec, idx):
    """Of the rows ``idx``: those a gradient's fit uses (input in its window, other inputs at base)."""
    w = spec["window"]
    tol = 1e-9 * max(1.0, abs(w["half_width"]))
    if not (data.has(spec["input"]) and data.has(spec["channel"]) and data.has(spec["regressor"])):
        return idx[:0]
    x = data.col(spec["input"], idx)
    m = (w["from"] - tol <= x) & (x <= w["to"] + tol)
    for n, v in spec["fixed"].items():
        if data.has(n):
            m &= ~(np.abs(data.col(n, idx) - v) > 1e-9 * max(1.0, abs(v)))
    return idx[m]


def _fit_label(spec, g, x=None) -> str:
    """``lateral_steer 0.2726 deg/kN, R² 1.0000, 11 pts``, and, when it is not the panel's axes
    (``x``, default the spec's input), what was fitted (``fit: -dX_mm vs dZ_mm``), on one line."""
    sx = "-" if spec["regressor_sign"] < 0 else ""
    sy = "-" if spec["channel_sign"] < 0 else ""
    r2 = g.get("r2")
    wheel = spec["key"].split(".", 1)[0] + " " if "." in spec["key"] else ""
    text = (f"{wheel}{spec['name']} {g['value']:.4g} {spec['unit']}" + (f", R² {r2:.4f}" if r2 is not None else "")
            + f", {g.get('n_points', '?')} pts")
    if sx or sy or spec["regressor"] != (x or spec["input"]):
        text += f" (fit: {sy}{spec['channel'].split('.')[-1]} vs {sx}{spec['regressor'].split('.')[-1]})"
    return text


def _draw_fit(ax, data, spec, g, idx, colour=FIT_COLOUR, label=True, x=None):
    """The fitted gradient on a panel of ``channel`` against the spec's input (or ``x``, an input
    swept in lockstep with it), over the rows ``idx`` of its window: the fit's prediction at each
    of those rows (a straight line when the regressor is the input itself), and the window shaded.
    A product of two slopes (``times``) draws its channel's own slope."""
    if g.get("value") is None or g.get("intercept") is None or not len(idx):
        return False
    xin = data.col(x or spec["input"], idx)
    xr = spec["regressor_sign"] * data.col(spec["regressor"], idx)
    slope = g["value"] / g["times_slope"] if spec.get("times") and g.get("times_slope") else g["value"]
    y = spec["channel_sign"] * (g["intercept"] + slope / spec["scale"] * xr)
    o = np.argsort(xin, kind="stable")
    ax.plot(xin[o], y[o], color=colour, lw=2.4, alpha=0.85, zorder=5, label=_fit_label(spec, g) if label else None)
    return True


def _shade_window(ax, spec):
    w = spec["window"]
    ax.axvspan(w["from"], w["to"], color=FIT_COLOUR, alpha=0.06, lw=0)


def _lines(ax, x, y, d, label=None, **kw):
    st = dict(_STYLE[d], **kw)
    n = len(x)
    if n > MAX_MARKERS and st.get("ls") != "none":
        st["markevery"] = max(1, n // MAX_MARKERS)
    ax.plot(x, y, label=label, **st)


class _Canvas:
    """One matplotlib figure reused for every plot of a run (cleared between plots)."""

    def __init__(self):
        Figure, Canvas = _mpl()
        from matplotlib.ticker import MaxNLocator
        self.locator = MaxNLocator
        self.fig = Figure(dpi=DPI)
        Canvas(self.fig)

    def new(self, w, h):
        self.fig.clear()
        self.fig.set_size_inches(w, h)
        return self.fig

    def grid(self, nr, nc, w, h, **kw):
        fig = self.new(w, h)
        axes = fig.subplots(nr, nc, squeeze=False, **kw)
        for ax in axes.flat:
            ax.xaxis.set_major_locator(self.locator(4))  # few ticks: each tick is costly to draw
            ax.yaxis.set_major_locator(self.locator(4))
            ax.tick_params(labelsize=8)
        return fig, axes

    def save(self, path):
        self.fig.savefig(path, dpi=DPI)
        self.fig.clear()
        return path


def write_plots(data, meta, plot_dir, gradients=None, loops=None) -> list:
    """Write the PNG plots of a run; returns their paths (see the module docstring).

    ``data``: a :class:`PlotData`, or the CSV rows (any iterable of dicts of strings).
    ``gradients``: the summary's fitted gradients (``summary["gradients"]``); computed from the
    rows when not given.
    """
    if not isinstance(data, PlotData):
        rows = data
        data = PlotData(meta)
        sb = SummaryBuilder(meta) if gradients is None else None
        for r in rows:
            data.add(r)
            if sb is not None:
                sb.add(r)
        if sb is not None:
            gradients = sb.gradients()
            loops = sb.loops.result() if sb.loops is not None else None
    specs = meta.get("gradients", [])
    if gradients is None:
        gradients = {}
    plot_dir = Path(plot_dir)
    plot_dir.mkdir(parents=True, exist_ok=True)
    out = []
    if data.n == 0:
        return out
    cv = _Canvas()
    drawn = set()
    chans = [c for c in list(MAIN) + ([data.force] if data.force else []) if data.has(c)]
    if data.wheels:  # an axle: a panel per wheel channel, the wheels overlaid, then the axle's own
        chans = [c for c in MAIN + ("pad_force_N",) if any(data.has(f"{w}.{c}") for w in data.wheels)]
        chans += [c for c in data.names or () if c.startswith("roll_") or c.endswith((".twist_deg", ".torque_Nm"))]
    for ph in (meta.get("sequence") or {}).get("phases", []):
        idx = data.rows_of(ph["name"])
        if len(idx) < 2:
            continue
        if ph["explicit"] and not ph["for_each"]:
            out.append(_bars(cv, data, idx, ph, plot_dir))
            continue
        x = ph["swept"][0]
        if not data.has(x):
            continue
        if ph["for_each"]:
            out.append(_family(cv, data, idx, ph, x, chans, specs, gradients, drawn, plot_dir))
            if len(ph["for_each"]) == 1:
                out.append(_heatmaps(cv, data, idx, ph, x, plot_dir))
            continue
        out.append(_channels(cv, data, idx, ph, x, chans, specs, gradients, drawn, meta, plot_dir))
        ack = (meta.get("model") or {}).get("ackermann")
        if ack and "rack_mm" in ph["swept"]:
            p = _ackermann_plot(cv, data, idx, ph, ack, meta, plot_dir)
            if p is not None:
                out.append(p)
        geo = [c for c in data.names if (c in GEOMETRY or c.endswith(".motion_ratio")) and c != x]
        if data.wheels:  # an axle: each metric once, the wheels overlaid on its panel
            geo = [c for c in GEOMETRY if any(data.has(f"{w}.{c}") for w in data.wheels)] + \
                [c for c in data.names if c.endswith(".motion_ratio") or c.startswith("axle_roll_centre")]
        if geo:
            out.append(_channels(cv, data, idx, ph, x, geo, specs, gradients, drawn, meta, plot_dir,
                                 what="geometry metrics"))
    by = [s for s in specs if s["by"] and s["key"] in gradients and len(s["by"]) == 1]
    if by:
        out.append(_by_groups(cv, by, gradients, plot_dir))
        drawn.update(s["key"] for s in by)
    rest = [s for s in specs if s["key"] not in drawn]
    if rest:
        p = _gradient_panels(cv, data, rest, gradients, plot_dir)
        if p is not None:
            out.append(p)
    if meta.get("loops"):
        p = loop_plot(cv, data, meta, loops, plot_dir)
        if p is not None:
            out.append(p)
    return out


ALL_ZERO = 1e-9  # a channel within this of zero in every step (mm, deg, N, ...) is drawn as "zero"


def roll_axis(data, x) -> str:
    """The x axis of a phase swept by ``x``: an axle's wheel travel (a roll or bounce sweep) is
    drawn against ``roll_angle_deg`` when the axle rolls in it, else ``x`` itself."""
    if data.wheels and data.has("roll_angle_deg") and x.split(".")[-1] == "wheel_travel_mm":
        return "roll_angle_deg"
    return x


def _channels(cv, data, idx, ph, x, chans, specs, gradients, drawn, meta, plot_dir, what="channels"):
    """Every channel of a sweep phase against the swept input (an axle's roll: the roll angle),
    the fitted gradients on their panels."""
    xa = roll_axis(data, x)
    if xa != x:
        xs = data.col(xa, idx)
        if not np.ptp(xs) > 0.0:  # no roll in this phase (a parallel bounce): the travel itself
            xa = x
    chans = [c for c in chans if c != xa]
    nr = max(1, math.ceil(len(chans) / 3))
    by_dir = [(d, data.rows_of(ph["name"], d)) for d in DIRECTIONS]
    by_dir = [(d, i) for d, i in by_dir if len(i)]
    fits = [s for s in specs if s["input"] in ph["swept"] and not s["by"]]  # lockstep inputs too
    wheels = [w for w in data.wheels]
    panels = []
    for ch in chans:
        series = [(w, f"{w}.{ch}") for w in wheels if data.has(f"{w}.{ch}")] if wheels and not data.has(ch) \
            else [("", ch)]
        mine = [sp for sp in fits if sp["channel"] in [c for _, c in series] and sp["key"] in gradients]
        panels.append((ch, series, mine))
    lines_per_row = [max([len(p[2]) for p in panels[r * 3:(r + 1) * 3]] or [0]) for r in range(nr)]
    extra = 0.16 * sum(lines_per_row)  # inches for the fitted gradients above the panels
    fig, axes = cv.grid(nr, 3, 11, 2.6 * nr + 1.3 + extra, sharex=True)
    handles = {}
    for ax, (ch, series, mine) in zip(axes.flat, panels):
        ys = [data.col(col, idx) for _, col in series]
        if all(np.all(np.abs(y) <= ALL_ZERO) for y in ys):  # say so, rather than plot 1e-15
            peak = max(float(np.abs(y).max()) if len(y) else 0.0 for y in ys)
            ax.text(0.5, 0.5, f"zero in every step\n(|value| <= {peak:.1g})", transform=ax.transAxes,
                    ha="center", va="center", fontsize=9, color="0.35")
            ax.set_yticks([])
            ax.set_ylabel(ch, fontsize=9)
            continue
        for k, (w, col) in enumerate(series):
            colour = {} if not w else {"color": WHEEL_COLOURS[k % len(WHEEL_COLOURS)]}
            for d, i in by_dir:
                _lines(ax, data.col(xa, i), data.col(col, i), d, label=f"{w} {_DIR_TEXT[d]}".strip(), **colour)
        titles = []
        for spec in mine:
            win = _window_rows(data, spec, idx)
            if _draw_fit(ax, data, spec, gradients[spec["key"]], win, label=False, x=xa):
                if not titles and spec["input"] == xa:
                    _shade_window(ax, spec)
                titles.append(_fit_label(spec, gradients[spec["key"]], xa))
                drawn.add(spec["key"])
        if titles:  # the fitted gradients, in the fit's colour, above their panel, one line each
            ax.set_title("\n".join(titles), fontsize=7, color=FIT_COLOUR, pad=3)
        ax.set_ylabel(ch, fontsize=9)
        ax.grid(alpha=0.3)
        for h in ax.get_lines():
            lab = h.get_label()
            if (lab in _DIR_TEXT.values() or lab.split(" ", 1)[-1] in _DIR_TEXT.values()) and lab not in handles:
                handles[lab] = h
    for ax in list(axes.flat)[len(chans):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel(xa, fontsize=9)
        ax.xaxis.set_tick_params(labelbottom=True)
    n_hidden = len(list(axes.flat)) - len(chans)
    for k in range(n_hidden):  # the last row's empty panels: label the x axis of the panel above
        col = 2 - k
        if nr > 1:
            axes[nr - 2, col].set_xlabel(xa, fontsize=9)
            axes[nr - 2, col].xaxis.set_tick_params(labelbottom=True)
    H = fig.get_figheight()
    items = list(handles.values()) + ([_fit_proxy(fig)] if drawn else [])
    ncol = min(4, max(1, len(items)))
    legend_rows = math.ceil(len(items) / ncol) if items else 0
    if items:  # under the panels: nothing above them but the title
        fig.legend(handles=items, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    model = meta.get("model") or {}
    run_of = f" on {model['name']}" if model.get("name") else ""
    against = xa if xa == x else f"{xa} (the roll of {x})"
    fig.suptitle(f"{meta['sequence']['name']}{run_of}: phase {ph['name']}, {what} against {against}", x=0.01,
                 ha="left", fontsize=11)
    top_in = 0.55 + 0.16 * lines_per_row[0]
    fig.subplots_adjust(left=0.07, right=0.985, bottom=(0.55 + 0.22 * legend_rows) / H, top=1 - top_in / H,
                        wspace=0.28, hspace=0.28 + 0.12 * max(lines_per_row[1:] or [0]))
    tail = "" if what == "channels" else "_" + _safe(what.split()[0])
    return cv.save(plot_dir / f"{_safe(ph['name'])}_{_safe(x)}{tail}.png")


def _ackermann_plot(cv, data, idx, ph, ack, meta, plot_dir):
    """An axle's steer sweep as a rig draws it: the inner wheel's steer against the outer's for
    each turn (ISO 8855 road-wheel angles, ``dSteer_deg``), with the ideal Ackermann inner angle
    ``cot(d_inner) = cot(d_outer) - track / wheelbase`` and parallel steer for reference."""
    kl, kr = f"{ack['left']}.dSteer_deg", f"{ack['right']}.dSteer_deg"
    if not (data.has(kl) and data.has(kr)):
        return None
    dl, dr = data.col(kl, idx), data.col(kr, idx)
    left = dl + dr > 0  # a left turn: the left wheel is the inner one
    inner = np.where(left, dl, -dr)
    outer = np.where(left, dr, -dl)
    fig = cv.new(11, 7.5)
    ax = fig.add_subplot(1, 1, 1)
    for mask, name, col, st in ((left, "left turns (inner: " + ack["left"] + ")", "tab:blue", "o-"),
                                (~left, "right turns (inner: " + ack["right"] + ")", "tab:green", "v--")):
        if mask.any():  # a symmetric axle: the two turns on top of each other
            o = np.argsort(outer[mask])
            ax.plot(outer[mask][o], inner[mask][o], st, ms=4, lw=1.4, color=col, label=name)
    top = float(np.nanmax(np.abs(outer))) if len(outer) else 0.0
    if top > 0:
        g = np.linspace(1e-3, top, 100)
        ideal = np.degrees(np.arctan(1.0 / (1.0 / np.tan(np.radians(g)) - ack["track_mm"] / ack["wheelbase_mm"])))
        ax.plot(g, ideal, color="k", lw=1.4, ls="--", label=f"ideal Ackermann (track {ack['track_mm']:g} mm, "
                                                             f"wheelbase {ack['wheelbase_mm']:g} mm)")
        ax.plot(g, g, color="0.5", lw=1.0, ls=":", label="parallel steer")
    ax.set_xlabel("outer wheel steer angle (deg)", fontsize=10)
    ax.set_ylabel("inner wheel steer angle (deg)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="upper left")
    model = (meta.get("model") or {}).get("name", "")
    fig.suptitle(f"{meta['sequence']['name']} on {model}: phase {ph['name']}, Ackermann (inner against outer steer)",
                 x=0.01, ha="left", fontsize=11)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.09, top=0.92)
    return cv.save(plot_dir / f"{_safe(ph['name'])}_ackermann.png")


def _fit_proxy(fig):
    from matplotlib.lines import Line2D
    return Line2D([], [], color=FIT_COLOUR, lw=2.4, label="fitted gradient (window shaded)")


def _bars(cv, data, idx, ph, plot_dir):
    labels = [data.label(i) for i in idx]
    fig, axes = cv.grid(2, 3, 12, 6.5)
    n = len(idx)
    for ax, ch in zip(axes.flat, MAIN[:6]):
        ax.bar(range(n), data.col(ch, idx), color="steelblue")
        if n <= 60:
            ax.set_xticks(range(n))
            ax.set_xticklabels(labels, rotation=70, fontsize=6, ha="right")
        else:
            ax.set_xlabel("step of the phase", fontsize=8)
        ax.set_title(ch, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"phase {ph['name']}: wheel channels per step", fontsize=11)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.2, top=0.9, wspace=0.3, hspace=0.75)
    return cv.save(plot_dir / f"{_safe(ph['name'])}_cases.png")


def _group_keys(data, idx, names):
    cols = np.column_stack([data.col(n, idx) for n in names]) if names else np.zeros((len(idx), 0))
    keys = sorted({tuple(float(v) for v in row) for row in cols})
    return cols, keys


def _family(cv, data, idx, ph, x, chans, specs, gradients, drawn, plot_dir):
    from matplotlib import colormaps
    fe = ph["for_each"]
    cols, keys = _group_keys(data, idx, fe)
    cmap = colormaps["viridis"]
    nr = max(1, math.ceil(len(chans) / 3))
    fig, axes = cv.grid(nr, 3, 11, 2.6 * nr + 0.6, sharex=True)
    fits = [s for s in specs if s["input"] == x and s["key"] in gradients]
    for ax, ch in zip(axes.flat, chans):
        for i, k in enumerate(keys):
            sel = idx[np.all(cols == np.array(k), axis=1)] if fe else idx
            o = np.argsort(data.col(x, sel), kind="stable")
            sel = sel[o]
            col = cmap(i / max(1, len(keys) - 1))
            ax.plot(data.col(x, sel), data.col(ch, sel), color=col, lw=1.2,
                    label=",".join(f"{n}={v:g}" for n, v in zip(fe, k)))
            for spec in fits:
                if spec["channel"] != ch:
                    continue
                g = gradients[spec["key"]]
                if spec["by"]:
                    if list(spec["by"]) != list(fe):
                        continue
                    grp = next((e for e in g.get("groups") or []
                                if all(abs(e.get(b, math.nan) - v) <= 1e-12 * max(1.0, abs(v)) for b, v in zip(fe, k))),
                               None)
                    if grp is not None:
                        _draw_fit(ax, data, spec, grp, _window_rows(data, spec, sel), colour=col, label=False)
                        drawn.add(spec["key"])
        ax.set_ylabel(ch, fontsize=9)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=6, loc="upper left", ncol=2)
    for ax in list(axes.flat)[len(chans):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel(x, fontsize=9)
    fig.suptitle(f"phase {ph['name']}: channels against {x} for each {', '.join(fe)}"
                 + (" (thick: fitted gradient per group)" if any(s["by"] for s in fits) else ""), fontsize=11)
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.07, top=1 - 0.6 / fig.get_figheight(), wspace=0.3,
                        hspace=0.12)
    return cv.save(plot_dir / f"{_safe(ph['name'])}_{_safe(x)}_family.png")


def grid_of(prow, x, y, ch):
    """(xs, ys, Z[len(ys), len(xs)]) of channel ``ch`` over the grid of inputs x and y.

    ``prow``: CSV rows (dicts), or ``(PlotData, indices)``."""
    if isinstance(prow, tuple) and len(prow) == 2 and isinstance(prow[0], PlotData):
        data, idx = prow
        X, Y, C = data.col(x, idx), data.col(y, idx), data.col(ch, idx)
    else:
        X = np.array([_f(r, x) for r in prow])
        Y = np.array([_f(r, y) for r in prow])
        C = np.array([_f(r, ch) for r in prow])
    xs = np.array(sorted(set(X.tolist())))
    ys = np.array(sorted(set(Y.tolist())))
    Z = np.full((len(ys), len(xs)), np.nan)
    if len(X):
        Z[np.searchsorted(ys, Y), np.searchsorted(xs, X)] = C
    return xs, ys, Z


def _heatmaps(cv, data, idx, ph, x, plot_dir):
    from matplotlib.colors import TwoSlopeNorm
    y = ph["for_each"][0]
    fig = cv.new(15, 4.6)
    axes = fig.subplots(1, 3, squeeze=False)
    xs, ys, cam = grid_of((data, idx), x, y, "dCamber_deg")
    _, _, tr = grid_of((data, idx), x, y, "dTrack_mm")
    comp = np.gradient(tr, xs, axis=1) * 1000.0 if len(xs) > 2 else np.full_like(tr, np.nan)
    for ax, Z, title in ((axes[0, 0], cam, "dCamber_deg"), (axes[0, 1], tr, "dTrack_mm"),
                         (axes[0, 2], comp, "local track compliance d dTrack/d" + x + " (mm/kN)")):
        spans_zero = bool(np.nanmin(Z) < 0 < np.nanmax(Z)) if np.isfinite(Z).any() else False
        if "compliance" in title and spans_zero:
            m = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="RdBu_r", norm=TwoSlopeNorm(0.0))
            ax.contour(xs, ys, Z, levels=[0.0], colors="k", linewidths=1.5)
        else:
            m = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="viridis")
        fig.colorbar(m, ax=ax)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"phase {ph['name']}: camber and track over {x} and {y} (black line: compliance sign change)",
                 fontsize=11)
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.12, top=0.85, wspace=0.25)
    return cv.save(plot_dir / f"{_safe(ph['name'])}_{_safe(x)}_{_safe(y)}_maps.png")


def _by_groups(cv, specs, gradients, plot_dir):
    """Each gradient fitted per group (``by``) against the group's value: one panel per gradient."""
    n = len(specs)
    nc = min(3, n)
    nr = math.ceil(n / nc)
    fig, axes = cv.grid(nr, nc, max(11.0, 3.8 * nc), 3.2 * nr + 0.5)
    for ax, spec in zip(axes.flat, specs):
        g = gradients[spec["key"]]
        b = spec["by"][0]
        pts = [(e[b], e["value"]) for e in g.get("groups") or [] if e.get("value") is not None and b in e]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", color=FIT_COLOUR, ms=4)
        ax.set_xlabel(b, fontsize=9)
        ax.set_ylabel(spec["unit"], fontsize=9)
        ax.set_title(spec["key"], fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle("gradients fitted per group (values in the gradient table)", fontsize=10)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.15, top=1 - 0.8 / fig.get_figheight(), wspace=0.35,
                        hspace=0.5)
    return cv.save(plot_dir / f"gradients_by_{_safe(specs[0]['by'][0])}.png")


def _gradient_panels(cv, data, specs, gradients, plot_dir):
    """One panel per gradient no channel panel shows: its rows, those in the window, the fit."""
    todo = []
    for spec in specs:
        if not (data.has(spec["channel"]) and data.has(spec["regressor"]) and data.has(spec["input"])):
            continue
        todo.append(spec)
    if not todo:
        return None
    n = len(todo)
    nc = min(3, n)
    nr = math.ceil(n / nc)
    fig, axes = cv.grid(nr, nc, max(11.0, 3.8 * nc), 3.2 * nr + 0.3)
    allidx = np.arange(data.n)
    for ax, spec in zip(axes.flat, todo):
        g = gradients.get(spec["key"], {})
        win = _window_rows(data, spec, allidx)
        xr = spec["regressor_sign"] * data.col(spec["regressor"])
        yr = spec["channel_sign"] * data.col(spec["channel"])
        ax.plot(xr, yr, ".", color="tab:blue", alpha=0.35, ms=3)
        ax.plot(xr[win], yr[win], "o", color="tab:blue", ms=3)
        if g.get("value") is not None and len(win):
            xx = np.array([xr[win].min(), xr[win].max()])
            ax.plot(xx, g["intercept"] + g["value"] / spec["scale"] * xx, "-", color=FIT_COLOUR, lw=2,
                    label=_fit_label(spec, g))
            ax.legend(fontsize=6, loc="upper left")
        sx = "-" if spec["regressor_sign"] < 0 else ""
        sy = "-" if spec["channel_sign"] < 0 else ""
        ax.set_xlabel(f"{sx}{spec['regressor']}", fontsize=8)
        ax.set_ylabel(f"{sy}{spec['channel']}", fontsize=8)
        ax.set_title(spec["key"], fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.15, top=1 - 0.4 / fig.get_figheight(), wspace=0.35,
                        hspace=0.5)
    return cv.save(plot_dir / "gradients.png")


# ------------------------------------------------------------------------------------------------
# The geometry drawing
# ------------------------------------------------------------------------------------------------
def _wheel_circle(centre, R, radius, n=48):
    t = np.linspace(0, 2 * np.pi, n)
    return np.array(centre)[None, :] + radius * (np.cos(t)[:, None] * R[:, 0][None, :] + np.sin(t)[:, None] * R[:, 2][None, :])


def _scaled_rotation(R, f):
    """The rotation R with its angle multiplied by f (same axis): magnified deflection of a rotation."""
    R = np.asarray(R, float)
    c = max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))
    th = math.acos(c)
    if th < 1e-12:
        return np.eye(3)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    nv = np.linalg.norm(v)
    if nv < 1e-15:
        return R
    k = v / nv
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = f * th
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * (K @ K)


def magnification(model, step, target=0.12) -> float:
    """A round factor (1, 2 or 5 x 10^k, at least 1) that makes the step's largest hardpoint
    displacement about ``target`` of the suspension's size on the drawing."""
    if step is None:
        return 1.0
    design = design_hardpoints(model)
    P = np.array(list(design.values()))
    size = float((P.max(0) - P.min(0)).max()) if len(P) else 1.0
    d = max((float(np.linalg.norm(np.asarray(step.hardpoints_mm[k]) - v)) for k, v in design.items()
             if k in step.hardpoints_mm), default=0.0)
    if not d > 0 or not math.isfinite(d):
        return 1.0
    want = target * size / d
    if want <= 1.0:
        return 1.0
    e = 10 ** math.floor(math.log10(want))
    return float(max(m * e for m in (1, 2, 5) if m * e <= want))


# the views of the drawing: (title, horizontal axis, vertical axis, flip horizontal for a left wheel)
_VIEWS = (("front view (from ahead)", 1, 2, False), ("top view (from above, X forward)", 0, 1, False),
          ("side view (from outside the wheel)", 0, 2, True))
_AXIS = ("X mm (forward)", "Y mm (left)", "Z mm (up)")


def _iso_basis(side):
    """Screen axes (right, up) of an axonometric view from ahead, outside and above the wheel."""
    az = math.radians(35.0 if side == "left" else -35.0)  # from +X towards the outside (+Y on a left wheel)
    el = math.radians(25.0)
    cam = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])  # towards the camera
    right = np.cross(-cam, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, -cam)


def _project_iso(P, side):
    right, up = _iso_basis(side)
    P = np.atleast_2d(P)
    return np.column_stack([P @ right, P @ up])


def draw_geometry_png(model, step=None, title="", exaggerate=None) -> bytes:
    """PNG of the design (grey) and, if given, the step's deformed geometry (red) with the
    deflections magnified ``exaggerate`` times (default :func:`magnification`: a round factor that
    makes the largest displacement visible; the factor is in the title and the legend). Four
    views: an axonometric one and the front, top and side views, each at equal scale."""
    return render_geometry_png(geometry_scene(model, step, exaggerate), title)


def geometry_scene(model, step=None, exaggerate=None) -> dict:
    """What :func:`render_geometry_png` draws, as plain numbers (no model object): the design and
    the magnified deformed shapes, the chassis bushings and the applied force. It can be
    pickled, so that another process can render it (``run_sequence(side_processes=True)``)."""
    f = float(exaggerate) if exaggerate is not None else magnification(model, step)
    design = design_hardpoints(model)
    w = model.wheel
    c0 = np.asarray(model.hardpoints[w.centre], float)
    shapes = [("design", design, "0.5", 1.6, np.eye(3), c0)]
    if step is not None:
        hp = {k: design[k] + f * (np.asarray(v, float) - design[k]) if k in design else np.asarray(v, float)
              for k, v in step.hardpoints_mm.items()}
        cw = c0 + f * (np.asarray(step.wheel_centre_mm, float) - c0)
        lab = "deformed" + (f", deflections x{f:g}" if f != 1 else ", true scale")
        shapes.append((lab, hp, FIT_COLOUR, 2.2, _scaled_rotation(step.wheel_rotation, f), cw))
    chassis = np.array([b.position_mm for b in model.bushings if b.side_a in ("chassis", "rack")], float)
    load = None
    if step is not None and np.linalg.norm(step.load_force_N) > 0:
        load = (np.asarray(step.load_point_mm, float), np.asarray(step.load_force_N, float))
    scene = {"exaggerate": f, "has_step": step is not None, "design": design, "links": links(model),
             "wheel_radius_mm": float(w.radius_mm), "shapes": shapes, "chassis": chassis, "load": load,
             "side": model.side}
    if getattr(model, "is_axle", False):  # every wheel of an axle, per shape: [(rotation, centre), ...]
        c0s = [np.asarray(model.hardpoints[o.centre], float) for o in model.wheels]
        wheels = [[(np.eye(3), c) for c in c0s]]
        if step is not None and getattr(step, "wheels", None):
            wheels.append([(_scaled_rotation(step.wheels[o.name].rotation, f),
                            c + f * (np.asarray(step.wheels[o.name].centre_mm, float) - c))
                           for o, c in zip(model.wheels, c0s)])
        scene["wheels"] = wheels
    return scene


def render_geometry_png(scene: dict, title="") -> bytes:
    """The PNG of a :func:`geometry_scene` (matplotlib, Agg)."""
    Figure, Canvas = _mpl()
    from matplotlib.ticker import MaxNLocator
    f, design, lk, shapes, chassis, load, side = (scene[k] for k in (
        "exaggerate", "design", "links", "shapes", "chassis", "load", "side"))
    radius_mm = scene["wheel_radius_mm"]
    fig = Figure(figsize=(11, 8.2), dpi=DPI)
    Canvas(fig)
    axes = fig.subplots(2, 2, squeeze=False)
    allp = np.vstack([np.array(list(design.values()))] + ([chassis] if len(chassis) else []))
    size = float((allp.max(0) - allp.min(0)).max())
    panels = [("3D view (from ahead, outside, above)", None)] + [(t, (i, j, flip)) for t, i, j, flip in _VIEWS]
    for ax, (ptitle, view) in zip(axes.flat, panels):
        if view is None:
            proj = lambda P: _project_iso(np.atleast_2d(P), side)  # noqa: E731
        else:
            i, j, flip = view
            proj = (lambda P, i=i, j=j: np.atleast_2d(P)[:, [i, j]])
        for k, (name, hp, col, lw, R, c) in enumerate(shapes):
            # every link of the shape in one line (NaN-separated): one artist, not one per link
            segs = []
            for _, keys in lk:
                pts = np.array([hp[k] for k in keys if k in hp])
                if len(pts) >= 2:
                    segs += [pts, np.full((1, 3), np.nan)]
            if segs:
                q = proj(np.vstack(segs))
                ax.plot(q[:, 0], q[:, 1], color=col, lw=lw, label=name, solid_capstyle="round")
            wheels = scene.get("wheels") or ()
            for Rw, cw in (wheels[k] if k < len(wheels) else [(R, c)]):  # an axle: every wheel (of the shapes it has)
                circ = proj(np.vstack([_wheel_circle(cw, Rw, radius_mm), np.full((1, 3), np.nan), cw[None, :]]))
                ax.plot(circ[:-2, 0], circ[:-2, 1], color=col, lw=0.9, ls=":")
                ax.plot(circ[-1:, 0], circ[-1:, 1], "+", color=col, ms=7)
        if len(chassis):
            q = proj(chassis)
            ax.plot(q[:, 0], q[:, 1], "s", color="k", ms=3.5, label="chassis bushings", ls="none")
        if load is not None:
            lp, F = load
            tip = lp - 0.2 * size * F / np.linalg.norm(F)  # the arrow points at the application point
            a, b = proj(tip)[0], proj(lp)[0]
            ax.annotate("", xy=b, xytext=a, arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=1.5))
            ax.plot([a[0]], [a[1]], ls="none", marker="none")  # the arrow's tail inside the view
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(ptitle, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(5))
        if view is None:
            ax.set_xticks([])
            ax.set_yticks([])
            o = proj(np.array([allp.min(0)]))[0]
            for k, (lab, col) in enumerate((("X", "tab:red"), ("Y", "tab:green"), ("Z", "tab:blue"))):
                e = np.zeros(3)
                e[k] = 0.12 * size
                t = proj(np.array([allp.min(0) + e]))[0]
                ax.annotate("", xy=t, xytext=o, arrowprops=dict(arrowstyle="->", color=col, lw=1))
                ax.text(t[0], t[1], lab, fontsize=7, color=col)
        else:
            i, j, flip = view
            ax.set_xlabel(_AXIS[i], fontsize=8)
            ax.set_ylabel(_AXIS[j], fontsize=8)
            if flip and side == "left":
                ax.invert_xaxis()
            ax.grid(alpha=0.25)
    h, l = axes[0, 0].get_legend_handles_labels()
    if load is not None:
        from matplotlib.lines import Line2D
        h.append(Line2D([], [], color="tab:blue", lw=1.5))
        l.append(f"applied force {np.linalg.norm(load[1]) / 1000:.3g} kN (direction)")
    fig.legend(h, l, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(title + (f" (deflections x{f:g})" if scene["has_step"] and f != 1 else ""), fontsize=10)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.1, top=0.92, wspace=0.15, hspace=0.22)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


# ------------------------------------------------------------------------------------------------
# HTML
# ------------------------------------------------------------------------------------------------
_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px}
th{background:#eee}pre{background:#f6f6f6;padding:1em;overflow:auto;font-size:12px}
img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}.bad{color:#b00;font-weight:bold}.ok{color:#070}"""


def _num(v, p=6):
    if v is None:
        return "&ndash;"
    if isinstance(v, float):
        return f"{v:.{p}g}"
    return html.escape(str(v))


def _gradient_table(summary) -> str:
    g = summary.get("gradients") or {}
    if not g:
        return "<p>This sequence reports no gradients.</p>"
    rows = ["<tr><th>gradient</th><th>group</th><th>value</th><th>unit</th><th>R²</th><th>points</th>"
            "<th>fit window</th><th>definition</th></tr>"]
    for key in sorted(g):
        e = g[key]
        w = e["window"]
        win = f"{w['input']} in [{w['from']:g}, {w['to']:g}] {w['unit']}"
        entries = e.get("groups") or [e]
        for sub in entries:
            grp = ", ".join(f"{b}={sub[b]:g}" for b in e.get("by", [])) or ""
            rows.append(f"<tr><td>{html.escape(key)}</td><td>{html.escape(grp)}</td><td>{_num(sub.get('value'))}</td>"
                        f"<td>{html.escape(e['unit'])}</td><td>{_num(sub.get('r2'), 6)}</td>"
                        f"<td>{sub.get('n_points', '')}</td><td>{html.escape(win)}</td>"
                        f"<td>{html.escape(e['definition'])}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def _design_geometry_table(summary) -> str:
    """The model's geometry metrics at the design position (``summary["model"]["design_geometry"]``)."""
    g = (summary.get("model") or {}).get("design_geometry")
    if not g:
        return ""
    inf = g.get("infinite") or {}
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{(('&minus;' if inf[k] == '-' else '') + '∞') if k in inf else _num(v, 6)}"
                   "</td></tr>" for k, v in g["values"].items())
    spin = (f"spin axis: {html.escape(g['spin_axis'])} (docs/model_format.md); " if g.get("spin_axis") else "")
    return (f"<h2>Geometry at the design position</h2><p>steering axis: {html.escape(g['steering_axis'])}; "
            f"{spin}definitions and signs in docs/geometry_metrics.md</p><table>" + rows + "</table>")


def _axle_tables(summary) -> str:
    """An axle's own results: the anti-roll bars' effective against ideal share of the roll
    stiffness, Ackermann, and the wheel-centre compliance matrix at design."""
    mod = summary.get("model") or {}
    if not mod.get("wheels"):
        return ""
    out = ["<h2>Axle</h2><p>wheels: " + ", ".join(f"{html.escape(w['name'])} ({w['side']})" for w in mod["wheels"])
           + "; anti-roll bars: " + (", ".join(html.escape(b) for b in mod.get("anti_roll_bars", [])) or "none")
           + " (docs/axles.md)</p>"]
    ideal = mod.get("anti_roll_bars_ideal") or {}
    g = summary.get("gradients") or {}
    if ideal:
        out.append("<table><tr><th>anti-roll bar</th><th>rate (N*m/deg)</th><th>ideal share of the roll stiffness "
                   "(N*m/deg: rate x (twist per roll)² with nothing in series)</th><th>effective share (N*m/deg, "
                   "fitted)</th><th>effective / ideal</th></tr>")
        for bar, d in ideal.items():
            eff = (g.get(f"{bar}.bar_roll_stiffness_Nm_per_deg") or {}).get("value")
            ratio = eff / d["ideal_roll_stiffness_Nm_per_deg"] if eff is not None and d["ideal_roll_stiffness_Nm_per_deg"] else None
            out.append(f"<tr><td>{html.escape(bar)}</td><td>{_num(d['rate_Nm_per_deg'], 4)}</td>"
                       f"<td>{_num(d['ideal_roll_stiffness_Nm_per_deg'], 5)}</td><td>{_num(eff, 5)}</td>"
                       f"<td>{'&ndash;' if ratio is None else f'{100 * ratio:.1f} %'}</td></tr>")
        out.append("</table><p>The bushings, pivots and joints act in series with the bar: at the wheels it gives "
                   "the effective share, less than the ideal one.</p>")
    ack = summary.get("ackermann")
    if ack and ack.get("turns"):
        out.append(f"<h3>Ackermann</h3><p>track {ack['track_mm']:g} mm, wheelbase {ack['wheelbase_mm']:g} mm; "
                   f"{html.escape(ack['definition'])}</p><table><tr><th>rack travel (mm)</th><th>turn</th>"
                   "<th>inner (deg)</th><th>outer (deg)</th><th>ideal inner (deg)</th><th>Ackermann</th>"
                   "<th>toe error (deg)</th></tr>")
        for t in ack["turns"]:
            pct = t.get("ackermann_pct")
            out.append(f"<tr><td>{t['rack_mm']:g}</td><td>{t['turn']}</td><td>{_num(t.get('inner_deg'), 5)}</td>"
                       f"<td>{_num(t.get('outer_deg'), 5)}</td><td>{_num(t.get('ideal_inner_deg'), 5)}</td>"
                       f"<td>{'&ndash;' if pct is None else f'{pct:.1f} %'}</td><td>{_num(t.get('toe_error_deg'), 4)}</td></tr>")
        out.append("</table>")
    C = mod.get("axle_compliance_design")
    if C:
        out.append("<h3>Wheel-centre compliance at design</h3><p>rows: displacement (mm) and rotation (deg) of "
                   "each wheel centre; columns: force (N) or moment (N*mm) at each wheel centre, and rack travel "
                   "(mm); the linear model's, nothing applied.</p><table><tr><th></th>"
                   + "".join(f"<th>{html.escape(c)}</th>" for c in C["columns"]) + "</tr>")
        for name, row in zip(C["rows"], C["values"]):
            out.append(f"<tr><th>{html.escape(name)}</th>" + "".join(f"<td>{v:.3g}</td>" for v in row) + "</tr>")
        out.append("</table>")
    return "".join(out)


def _trim_rows(s) -> str:
    """Table rows: the static wheel load held (and where it came from), its warning, and the
    command line's ``--set`` overrides."""
    from ..kc.rows import static_load_text
    seq = s.get("sequence") or {}
    out = []
    line = static_load_text(s)
    if line:
        out.append(f"<tr><th>static load</th><td>{html.escape(line[len('static load '):])}</td></tr>")
        warn = (s.get("static_load") or {}).get("warning")
        if warn:
            out.append(f"<tr><th>static load warning</th><td class='bad'>WARNING: {html.escape(warn)}</td></tr>")
    elif "wheel_travel_mm" in [n.split(".")[-1] for n in seq.get("inputs") or []]:
        out.append("<tr><th>static load</th><td>wheel travel imposed (displacement control): the wheel load is "
                   "the pad force, the spring preloads hold it at zero travel</td></tr>")
    if seq.get("overrides"):
        out.append("<tr><th>--set</th><td>" + html.escape(", ".join(f"{o['name']}={o['value']}"
                                                                    for o in seq["overrides"])) + "</td></tr>")
    return "".join(out)


def _report_parts(*, model, sequence_text, summary, plots, geometry_png, notes, geometry_text):
    """The pieces of ``report.html`` in order (one per plot, one per step of the solver table)."""
    s = summary
    st = s.get("steps", {})
    ok = st.get("all_converged")
    seq = s.get("sequence") or {}
    yield (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>virtual_kc: {html.escape(seq.get('name', ''))}"
           f"</title><style>{_CSS}</style></head><body>")
    yield f"<h1>virtual_kc run: {html.escape(seq.get('name', ''))}</h1>"
    yield f"<p>{html.escape(seq.get('description', ''))}</p>"
    yield _design_geometry_table(s)
    run = s.get("run") or {}
    yield ("<table>"
           f"<tr><th>model</th><td>{html.escape(model.name)} ({html.escape(Path(model.file).name)}, "
           f"{html.escape(model.side) + ' wheel' if not getattr(model, 'is_axle', False) else f'{len(model.wheels)} wheels'}, "
           f"{model.n_unknowns} unknowns)</td></tr>"
           f"<tr><th>status</th><td class='{'ok' if ok else 'bad'}'>{html.escape(s.get('status', ''))}: "
           f"{st.get('converged')} of {st.get('planned')} steps converged</td></tr>"
           f"<tr><th>expected</th><td>{html.escape(seq.get('expect', ''))} "
           f"({'met' if s.get('expectation_met') else 'NOT met'})</td></tr>"
           f"<tr><th>started</th><td>{html.escape(str(run.get('started')))}</td></tr>"
           + _trim_rows(s) +
           f"<tr><th>solver</th><td>total {_num((s.get('solver') or {}).get('total_solve_ms'), 4)} ms, "
           f"max {_num((s.get('solver') or {}).get('max_iterations'))} iterations per step</td></tr></table>")
    if st.get("failures"):
        yield "<h2>Failed steps</h2><table><tr><th>step</th><th>label</th><th>load fraction</th><th>message</th></tr>"
        for f in st["failures"]:
            yield (f"<tr><td>{f['step']}</td><td>{html.escape(f['label'])}</td><td>{_num(f.get('load_fraction'))}"
                   f"</td><td>{html.escape(f['message'])}</td></tr>")
        yield "</table>"
    warn = s.get("warnings") or {}
    if warn.get("steps"):
        kinds = ", ".join(f"{html.escape(k)} {v}" for k, v in sorted((warn.get("by_kind") or {}).items()))
        yield (f"<h2>Validity warnings</h2><p class='bad'>{warn['steps']} of {st.get('solved')} steps are outside "
               f"the range where the model means something ({kinds}): the numbers are the model's, the model "
               "is out of its range.</p><table><tr><th>step</th><th>label</th><th>warnings</th></tr>")
        for w in warn.get("first_steps") or []:
            yield (f"<tr><td>{w['step']}</td><td>{html.escape(w['label'])}</td>"
                   f"<td>{'<br>'.join(html.escape(t) for t in w['warnings'].split('; '))}</td></tr>")
        yield "</table>"
        if warn["steps"] > len(warn.get("first_steps") or []):
            yield "<p>(the first steps only; every step's warnings are in the warnings column of results.csv)</p>"
    yield "<h2>Gradients</h2>" + _gradient_table(s)
    yield loops_table(s)
    yield _axle_tables(s)
    if plots:
        yield ("<h2>Plots</h2><p>Each channel against the swept input: loading solid (o), unloading dashed (v); "
               "each fitted gradient in red over its fit window (shaded), its value, unit and R² in the "
               "panel's legend.</p>")
        for p in plots:
            data = base64.b64encode(Path(p).read_bytes()).decode("ascii")
            yield f"<div><img alt='{html.escape(Path(p).name)}' src='data:image/png;base64,{data}'></div>"
    if geometry_png:
        yield f"<h2>Geometry at the peak load</h2><p>{html.escape(geometry_text)}</p>"
        yield f"<img alt='geometry' src='data:image/png;base64,{base64.b64encode(geometry_png).decode('ascii')}'>"
    yield "<h2>Model hardpoints (design, mm)</h2><table><tr><th>point</th><th>X</th><th>Y</th><th>Z</th></tr>"
    for k, v in model.hardpoints.items():
        yield f"<tr><td>{html.escape(k)}</td><td>{v[0]:g}</td><td>{v[1]:g}</td><td>{v[2]:g}</td></tr>"
    yield "</table>"
    yield "<h2>Sequence</h2><pre>" + html.escape(sequence_text or "") + "</pre>"
    per = (s.get("solver") or {}).get("per_step", [])
    yield (f"<details><summary>Solver statistics per step ({len(per)})</summary><table><tr><th>step</th>"
           "<th>label</th><th>converged</th><th>iterations</th><th>substeps</th><th>residual N</th>"
           "<th>residual N*mm</th><th>ms</th></tr>")
    for p in per:
        yield (f"<tr><td>{p['step']}</td><td>{html.escape(p['label'])}</td><td>{p['converged']}</td>"
               f"<td>{p['iterations']}</td><td>{p['substeps']}</td><td>{_num(p['residual_N'], 3)}</td>"
               f"<td>{_num(p['residual_Nmm'], 3)}</td><td>{_num(p['solve_ms'], 4)}</td></tr>")
    yield "</table></details>"
    allnotes = list(s.get("notes") or []) + list(notes)
    if allnotes:
        yield "<h2>Notes</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in allnotes) + "</ul>"
    yield "</body></html>\n"


def write_report(path, *, model, sequence_text, summary, plots=(), geometry_png=None, notes=(),
                 geometry_text="Design (grey) and deformed (red) geometry.") -> Path:
    """Write the self-contained ``report.html`` (streamed to a temporary name, then renamed)."""
    return write_text_parts(path, _report_parts(model=model, sequence_text=sequence_text, summary=summary,
                                                plots=plots, geometry_png=geometry_png, notes=notes,
                                                geometry_text=geometry_text))


# ------------------------------------------------------------------------------------------------
# The sink
# ------------------------------------------------------------------------------------------------
class _PeakTracker:
    """Keeps the one converged step farthest from the base state, without keeping the others.

    Distance: the sum over swept inputs of |input - base| / span, with the spans taken from the
    sequence's planned steps (known before the run starts), so memory stays flat on long runs.
    """

    def __init__(self, planned_inputs, base):
        self.base = dict(base)
        names = sorted({n for inp in planned_inputs for n in inp})
        span = {}
        for n in names:
            dev = max((abs(inp.get(n, 0.0) - self.base.get(n, 0.0)) for inp in planned_inputs), default=0.0)
            if dev > 0:
                span[n] = dev
        self.span = span
        self.best = None
        self.best_score = -1.0

    def offer(self, step):
        if not step.converged:
            return
        score = sum(abs(step.inputs.get(n, 0.0) - self.base.get(n, 0.0)) / s for n, s in self.span.items())
        if score > self.best_score or not self.span:  # with nothing swept: the last converged step
            self.best, self.best_score = step, score


def _submit(renderer, function, *args, **kwargs):
    """Start ``function`` in a side process; None (render here) if that process is gone."""
    try:
        return renderer.submit(function, *args, **kwargs)
    except SideProcessError:
        return None


def _result_or_here(call, function, *args, **kwargs):
    """The side process's result; if it failed or there is none, ``function`` run here (so a
    crashed side process costs time, never a plot)."""
    if call is not None:
        try:
            return call.result()
        except SideProcessError:
            pass
    return function(*args, **kwargs)


def warm_up() -> None:
    """Import matplotlib and draw a small text figure: in a side process started at the beginning
    of a run, it pays matplotlib's import and font loading while the run solves."""
    Figure, Canvas = _mpl()
    fig = Figure(figsize=(1, 1), dpi=DPI)
    Canvas(fig)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_title("warm up", fontsize=9)
    fig.savefig(io.BytesIO(), format="png", dpi=DPI)


class ReportSink:
    """On close writes ``summary.json``, ``plots/*.png`` and ``report.html``, in flat memory.

    With ``csv_path`` the rows are read back from that CSV at close (close this sink after the
    CSV sink), so ``summary.json`` is always what the CSV rows rebuild; they are streamed once
    into a :class:`~virtual_kc.kc.rows.SummaryBuilder` and a :class:`PlotData` and not kept.
    Without it each step's row is fed to them as it is written. Only the peak step (for the
    drawing) is kept as a StepRecord.

    ``plots=False`` skips the plots and the report (summary only). Plot or report failures do not
    lose the summary: they are recorded in :attr:`notes` and in the report if it can be written.
    """

    def __init__(self, run_dir, *, model, sequence, meta, plots=True, csv_path=None, renderers=()):
        self.run_dir = Path(run_dir)
        # side processes (virtual_kc.sinks.side_process) that render the plots and the drawing
        # while this process goes on: the first renders the plots, the last the drawing
        self.renderers = list(renderers)
        self.csv_path = Path(csv_path) if csv_path is not None else None
        self.model = model
        self.sequence = sequence
        self.meta = meta
        self.plots = plots
        self._peak = None
        self._builder = None
        self._data = None
        self.summary = None
        self.notes = []
        self.files = {}
        self._open = False

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _fresh(self):
        self._builder = SummaryBuilder(self.meta)
        self._data = PlotData(self.meta) if self.plots else None

    def _add(self, row):
        self._builder.add(row)
        if self._data is not None:
            self._data.add(row)

    def open(self):
        self._open = True
        planned = [st.inputs for st in self.sequence.steps()]
        self._peak = _PeakTracker(planned, self.meta["sequence"]["base"])
        self._fresh()

    def write(self, step):
        if self.csv_path is None:  # otherwise the rows are read back from results.csv at close
            self._add(row_of(step))
        self._peak.offer(step)

    def close(self):
        if not self._open:
            return
        self._open = False
        if self.csv_path is not None:
            # the truth is what results.csv holds (a run interrupted between two sinks' writes
            # must not give a summary that the CSV rows do not rebuild)
            self._fresh()
            for p in (self.csv_path, self.csv_path.with_name(self.csv_path.name + ".partial")):
                if p.is_file():
                    for row in iter_csv(p):
                        self._add(row)
                    break
        self.summary = self._builder.summary()
        self._builder = None
        self.files["summary"] = write_summary(self.run_dir / "summary.json", self.summary)
        if not self.plots:
            return
        gradients = self.summary.get("gradients") or {}
        peak = self._peak.best if self._peak is not None else None
        title = f"{self.model.name}: design and step {peak.label}" if peak is not None else self.model.name
        scene = None
        try:
            scene = geometry_scene(self.model, peak, magnification(self.model, peak))
        except Exception as e:  # noqa: BLE001 - a drawing must never lose the run's results
            self.notes.append(f"3D drawing failed: {type(e).__name__}: {e}")
        plots_call = geo_call = None
        if self.renderers:  # both start now, on the other core(s); collected below
            plots_call = _submit(self.renderers[0], "virtual_kc.report.run_report:write_plots", self._data,
                                 self.meta, self.run_dir / "plots", gradients=gradients,
                                 loops=self.summary.get("loops"))
            if scene is not None:
                geo_call = _submit(self.renderers[-1], "virtual_kc.report.run_report:render_geometry_png",
                                   scene, title)
        plot_paths = []
        try:
            plot_paths = _result_or_here(plots_call, write_plots, self._data, self.meta,
                                         self.run_dir / "plots", gradients=gradients,
                                         loops=self.summary.get("loops"))
        except Exception as e:  # noqa: BLE001 - a plot must never lose the run's results
            self.notes.append(f"plots failed: {type(e).__name__}: {e}")
        self._data = None
        geo = None
        geo_text = ""
        if scene is not None:
            try:
                geo = _result_or_here(geo_call, render_geometry_png, scene, title)
                f = scene["exaggerate"]
                geo_text = ("Design (grey) and the deformed geometry (red) at the step farthest from the base state"
                            + (f", deflections magnified x{f:g} (true scale: divide the displacements from the "
                               f"design by {f:g})" if f != 1 else ", true scale") + "; the arrow shows the applied "
                            "force's direction at its point. Views: axonometric, front, top and side.")
            except Exception as e:  # noqa: BLE001
                self.notes.append(f"3D drawing failed: {type(e).__name__}: {e}")
        self.files["plots"] = plot_paths
        self.files["report"] = write_report(self.run_dir / "report.html", model=self.model,
                                            sequence_text=self.sequence.text, summary=self.summary,
                                            plots=plot_paths, geometry_png=geo, notes=self.notes,
                                            geometry_text=geo_text)


__all__ = ["write_plots", "write_report", "draw_geometry_png", "geometry_scene", "render_geometry_png",
           "magnification", "ReportSink", "PlotData", "grid_of", "warm_up"]
