"""The run's plots: each channel against the driving input with its gradients' fit lines and windows, roll channels against the roll angle, the Ackermann curve, gradient bars, heat maps and panels by group (PNG, matplotlib on first use)."""
from __future__ import annotations

import math
import re
from array import array
from pathlib import Path
import numpy as np
from ..kc.rows import SummaryBuilder, parse
from . import axle_report
from .loops_report import loop_plot


STEERING_PLOTTED = ("steering.rack_travel_mm", "steering.rack_travel_rel_mm", "steering.wheel_torque_Nm",
                    "steering.torsion_bar_twist_deg")


def mod_steering(meta) -> bool:
    """True when the run's model has a steering system (run metadata ``model.steering``)."""
    return bool((meta.get("model") or {}).get("steering"))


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


def figure_classes():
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
            if mod.get("steering"):  # a steering system's channels (docs/steering.md)
                axle += list(STEERING_PLOTTED) + ["rack_force_N"]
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
        Figure, Canvas = figure_classes()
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
    specs = [s for s in meta.get("gradients", []) if not s.get("terms")]  # an axle figure: in the tables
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
        chans += [c for c in STEERING_PLOTTED + ("rack_force_N",) if data.has(c) and mod_steering(meta)]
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
    out += [p for p in (axle_report.wheel_rate_curve(cv, data, meta, plot_dir),
                        axle_report.breakdown_plot(cv, meta, plot_dir)) if p is not None]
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
