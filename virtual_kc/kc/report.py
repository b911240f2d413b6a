"""Plots and the self-contained HTML report of a run, built from the CSV rows and the run metadata.

:func:`write_plots` draws, per phase, every wheel channel against the swept input (loading
``up`` and unloading ``down`` told apart, the fitted gradients drawn over their windows), one
figure per gradient, bar charts for explicit load cases and, for a phase swept over a grid
(``for_each`` times a sweep, e.g. the paper's Section 6), heat maps of camber, track and the
local track compliance with its zero contour. :func:`write_report` writes ``report.html``: the
model and its hardpoints, the sequence, the gradient table, the plots (base64 PNG) and a 3D
drawing of the design and the deformed geometry at the peak load.

:class:`ReportSink` is the last sink of a run: it collects the rows and, on close, writes
``summary.json`` (first, atomically), the plots and the report.
"""
from __future__ import annotations

import base64
import html
import io
import math
import re
from pathlib import Path

import numpy as np

from .geometry import design_hardpoints, links
from .rows import read_csv, row_of, summary_from_rows, write_summary

MAIN = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg", "dTrack_mm", "dWheelbase_mm")
_STYLE = {"up": dict(ls="-", marker="o", ms=3), "down": dict(ls="--", marker="v", ms=3),
          "hold": dict(ls="none", marker="x", ms=5), "step": dict(ls="-", marker="o", ms=3)}


def _plt():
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


def _force_channel(rows):
    keys = rows[0].keys() if rows else ()
    if "pad_force_N" in keys:
        return "pad_force_N"
    for k in keys:
        if k.endswith(".force_N") and not k.startswith("C_"):
            return k
    return None


def _save(fig, path, plt):
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _gradient_line(ax, spec, res, x_is_input: bool):
    """Draw a fitted gradient over its window on an axis of channel vs input."""
    if res.get("value") is None or res.get("intercept") is None:
        return
    w = spec["window"]
    xs = np.linspace(w["from"], w["to"], 2)
    xr = spec["regressor_sign"] * xs
    y = spec["channel_sign"] * (res["intercept"] + res["value"] / spec["scale"] * xr)
    ax.plot(xs, y, color="crimson", lw=2.2, alpha=0.8,
            label=f"fit {res['value']:.4g} {spec['unit']}")


def write_plots(rows, meta, plot_dir) -> list:
    """Write the PNG plots of a run; returns their paths (see the module docstring)."""
    plt = _plt()
    plot_dir = Path(plot_dir)
    plot_dir.mkdir(parents=True, exist_ok=True)
    out = []
    conv = [r for r in rows if r.get("converged") == "true"]
    specs = meta.get("gradients", [])
    summary_g = summary_from_rows(rows, meta)["gradients"] if specs else {}
    force = _force_channel(rows)
    for ph in (meta.get("sequence") or {}).get("phases", []):
        prow = [r for r in conv if r.get("phase") == ph["name"]]
        if len(prow) < 2:
            continue
        if ph["explicit"] and not ph["for_each"]:
            out.append(_bars(plt, prow, ph, plot_dir))
            continue
        x = ph["swept"][0]
        chans = list(MAIN) + ([force] if force else [])
        if ph["for_each"]:
            out.append(_family(plt, prow, ph, x, chans, plot_dir))
            if len(ph["for_each"]) == 1:
                out.append(_heatmaps(plt, prow, ph, x, plot_dir))
            continue
        fig, axes = plt.subplots(3, 3, figsize=(13, 10), squeeze=False)
        for ax, ch in zip(axes.flat, chans):
            for d in ("up", "down", "hold", "step"):
                pts = [r for r in prow if r.get("direction") == d]
                if pts:
                    ax.plot([_f(r, x) for r in pts], [_f(r, ch) for r in pts], label=d, **_STYLE[d])
            for spec in specs:
                if spec["input"] == x and spec["channel"] == ch and spec["regressor"] == x and not spec["by"]:
                    _gradient_line(ax, spec, summary_g.get(spec["key"], {}), True)
            ax.set_xlabel(x)
            ax.set_ylabel(ch)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        for ax in list(axes.flat)[len(chans):]:
            ax.axis("off")
        fig.suptitle(f"{meta['sequence']['name']}: phase {ph['name']} (solid: loading, dashed: unloading)")
        fig.tight_layout()
        out.append(_save(fig, plot_dir / f"{_safe(ph['name'])}_{_safe(x)}.png", plt))
    for spec in specs:
        p = _gradient_plot(plt, conv, spec, summary_g.get(spec["key"], {}), plot_dir)
        if p is not None:
            out.append(p)
    return out


def _bars(plt, prow, ph, plot_dir):
    labels = [r["label"] for r in prow]
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), squeeze=False)
    for ax, ch in zip(axes.flat, MAIN[:6]):
        ax.bar(range(len(prow)), [_f(r, ch) for r in prow], color="steelblue")
        ax.set_xticks(range(len(prow)))
        ax.set_xticklabels(labels, rotation=70, fontsize=6)
        ax.set_title(ch)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"phase {ph['name']}: wheel channels per step")
    fig.tight_layout()
    return _save(fig, plot_dir / f"{_safe(ph['name'])}_cases.png", plt)


def _family(plt, prow, ph, x, chans, plot_dir):
    fe = ph["for_each"]
    keys = sorted({tuple(_f(r, n) for n in fe) for r in prow})
    cmap = plt.get_cmap("viridis")
    fig, axes = plt.subplots(3, 3, figsize=(13, 10), squeeze=False)
    for ax, ch in zip(axes.flat, chans):
        for i, k in enumerate(keys):
            pts = [r for r in prow if tuple(_f(r, n) for n in fe) == k]
            pts.sort(key=lambda r: _f(r, x))
            ax.plot([_f(r, x) for r in pts], [_f(r, ch) for r in pts], color=cmap(i / max(1, len(keys) - 1)),
                    label=",".join(f"{n}={v:g}" for n, v in zip(fe, k)), lw=1.2)
        ax.set_xlabel(x)
        ax.set_ylabel(ch)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=6)
    for ax in list(axes.flat)[len(chans):]:
        ax.axis("off")
    fig.suptitle(f"phase {ph['name']}: channels against {x} for each {', '.join(fe)}")
    fig.tight_layout()
    return _save(fig, plot_dir / f"{_safe(ph['name'])}_{_safe(x)}_family.png", plt)


def grid_of(prow, x, y, ch):
    """(xs, ys, Z[len(ys), len(xs)]) of channel ``ch`` over the grid of inputs x and y."""
    xs = sorted({_f(r, x) for r in prow})
    ys = sorted({_f(r, y) for r in prow})
    Z = np.full((len(ys), len(xs)), np.nan)
    for r in prow:
        Z[ys.index(_f(r, y)), xs.index(_f(r, x))] = _f(r, ch)
    return np.array(xs), np.array(ys), Z


def _heatmaps(plt, prow, ph, x, plot_dir):
    y = ph["for_each"][0]
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8), squeeze=False)
    xs, ys, cam = grid_of(prow, x, y, "dCamber_deg")
    _, _, tr = grid_of(prow, x, y, "dTrack_mm")
    comp = np.gradient(tr, xs, axis=1) * 1000.0 if len(xs) > 2 else np.full_like(tr, np.nan)
    for ax, Z, title in ((axes[0, 0], cam, "dCamber_deg"), (axes[0, 1], tr, "dTrack_mm"),
                         (axes[0, 2], comp, "local track compliance d dTrack/d" + x + " (mm/kN)")):
        spans_zero = bool(np.nanmin(Z) < 0 < np.nanmax(Z)) if np.isfinite(Z).any() else False
        if "compliance" in title and spans_zero:
            from matplotlib.colors import TwoSlopeNorm
            m = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="RdBu_r", norm=TwoSlopeNorm(0.0))
            ax.contour(xs, ys, Z, levels=[0.0], colors="k", linewidths=1.5)
        else:
            m = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="viridis")
        fig.colorbar(m, ax=ax)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"phase {ph['name']}: camber and track over {x} and {y} (black line: compliance sign change)")
    fig.tight_layout()
    return _save(fig, plot_dir / f"{_safe(ph['name'])}_{_safe(x)}_{_safe(y)}_maps.png", plt)


def _gradient_plot(plt, conv, spec, res, plot_dir):
    inp = spec["input"]
    reg = spec["regressor"]
    ch = spec["channel"]
    pts = [r for r in conv if ch in r and reg in r and inp in r]
    if len(pts) < 2:
        return None
    fig, ax = plt.subplots(figsize=(7, 5))
    w = spec["window"]
    groups = res.get("groups") if spec["by"] else [res]
    cmap = plt.get_cmap("viridis")
    for i, g in enumerate(groups or []):
        sel = pts
        if spec["by"]:
            sel = [r for r in pts if all(abs(_f(r, b) - g.get(b, math.nan)) <= 1e-12 * max(1, abs(g.get(b, 0)))
                                         for b in spec["by"])]
        inwin = [r for r in sel if w["from"] - 1e-9 <= _f(r, inp) <= w["to"] + 1e-9]
        col = cmap(i / max(1, len(groups) - 1)) if spec["by"] else "tab:blue"
        xr = [spec["regressor_sign"] * _f(r, reg) for r in sel]
        yr = [spec["channel_sign"] * _f(r, ch) for r in sel]
        ax.plot(xr, yr, ".", color=col, alpha=0.35)
        ax.plot([spec["regressor_sign"] * _f(r, reg) for r in inwin],
                [spec["channel_sign"] * _f(r, ch) for r in inwin], "o", color=col, ms=4)
        if g.get("value") is not None and inwin:
            xx = np.array([min(spec["regressor_sign"] * _f(r, reg) for r in inwin),
                           max(spec["regressor_sign"] * _f(r, reg) for r in inwin)])
            lab = ",".join(f"{b}={g[b]:g}" for b in spec["by"]) + " " if spec["by"] else ""
            r2 = g.get("r2")
            ax.plot(xx, g["intercept"] + g["value"] / spec["scale"] * xx, "-", color="crimson" if not spec["by"] else col,
                    lw=2, label=f"{lab}{g['value']:.4g} {spec['unit']}" + (f", R²={r2:.4f}" if r2 is not None else ""))
    sx = {1.0: "", -1.0: "-"}.get(spec["regressor_sign"], "")
    sy = {1.0: "", -1.0: "-"}.get(spec["channel_sign"], "")
    ax.set_xlabel(f"{sx}{reg}")
    ax.set_ylabel(f"{sy}{ch}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{spec['key']}\nfit window {inp} in [{w['from']:g}, {w['to']:g}] {w['unit']}", fontsize=9)
    fig.tight_layout()
    return _save(fig, plot_dir / f"gradient_{_safe(spec['key'])}.png", plt)


# ------------------------------------------------------------------------------------------------
# 3D drawing
# ------------------------------------------------------------------------------------------------
def _wheel_circle(centre, R, radius, n=48):
    t = np.linspace(0, 2 * np.pi, n)
    return np.array(centre)[None, :] + radius * (np.cos(t)[:, None] * R[:, 0][None, :] + np.sin(t)[:, None] * R[:, 2][None, :])


def draw_geometry_png(model, step=None, title="") -> bytes:
    """PNG of a matplotlib 3D drawing: design (grey) and, if given, the step's deformed geometry (red, true scale)."""
    plt = _plt()
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    design = design_hardpoints(model)
    lk = links(model)
    w = model.wheel
    allpts = []
    for name, hp, col, lw, R, c in (
            ("design", design, "0.45", 1.5, np.eye(3), model.hardpoints[w.centre]),
            ("deformed", step.hardpoints_mm if step is not None else None, "crimson", 2.2,
             None if step is None else np.asarray(step.wheel_rotation), None if step is None else step.wheel_centre_mm)):
        if hp is None:
            continue
        first = True
        for ln, keys in lk:
            pts = np.array([hp[k] for k in keys if k in hp])
            if len(pts) < 2:
                continue
            allpts.append(pts)
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=col, lw=lw, label=name if first else None)
            first = False
        circ = _wheel_circle(c, R, w.radius_mm)
        ax.plot(circ[:, 0], circ[:, 1], circ[:, 2], color=col, lw=0.8, ls=":")
        allpts.append(circ)
    chassis = [b.position_mm for b in model.bushings if b.side_a in ("chassis", "rack")]
    if chassis:
        c = np.array(chassis)
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], color="k", marker="s", s=12, label="chassis bushings")
    P = np.vstack(allpts)
    mid = 0.5 * (P.max(0) + P.min(0))
    half = 0.5 * float((P.max(0) - P.min(0)).max())
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("X mm (forward)")
    ax.set_ylabel("Y mm (left)")
    ax.set_zlabel("Z mm (up)")
    ax.view_init(elev=18, azim=-125 if model.side == "left" else -55)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title, fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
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


def write_report(path, *, model, sequence_text, summary, plots=(), geometry_png=None, notes=()) -> Path:
    """Write the self-contained ``report.html``."""
    s = summary
    st = s.get("steps", {})
    ok = st.get("all_converged")
    seq = s.get("sequence") or {}
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>virtual_kc: {html.escape(seq.get('name', ''))}"
             f"</title><style>{_CSS}</style></head><body>"]
    parts.append(f"<h1>virtual_kc run: {html.escape(seq.get('name', ''))}</h1>")
    parts.append(f"<p>{html.escape(seq.get('description', ''))}</p>")
    run = s.get("run") or {}
    parts.append("<table>"
                 f"<tr><th>model</th><td>{html.escape(model.name)} ({html.escape(Path(model.file).name)}, "
                 f"{html.escape(model.side)} wheel, {model.n_unknowns} unknowns)</td></tr>"
                 f"<tr><th>status</th><td class='{'ok' if ok else 'bad'}'>{html.escape(s.get('status', ''))}: "
                 f"{st.get('converged')} of {st.get('planned')} steps converged</td></tr>"
                 f"<tr><th>expected</th><td>{html.escape(seq.get('expect', ''))} "
                 f"({'met' if s.get('expectation_met') else 'NOT met'})</td></tr>"
                 f"<tr><th>started</th><td>{html.escape(str(run.get('started')))}</td></tr>"
                 f"<tr><th>solver</th><td>total {_num((s.get('solver') or {}).get('total_solve_ms'), 4)} ms, "
                 f"max {_num((s.get('solver') or {}).get('max_iterations'))} iterations per step</td></tr></table>")
    if st.get("failures"):
        parts.append("<h2>Failed steps</h2><table><tr><th>step</th><th>label</th><th>load fraction</th><th>message</th></tr>")
        for f in st["failures"]:
            parts.append(f"<tr><td>{f['step']}</td><td>{html.escape(f['label'])}</td><td>{_num(f.get('load_fraction'))}"
                         f"</td><td>{html.escape(f['message'])}</td></tr>")
        parts.append("</table>")
    parts.append("<h2>Gradients</h2>" + _gradient_table(s))
    if plots:
        parts.append("<h2>Plots</h2>")
        for p in plots:
            data = base64.b64encode(Path(p).read_bytes()).decode("ascii")
            parts.append(f"<div><img alt='{html.escape(Path(p).name)}' src='data:image/png;base64,{data}'></div>")
    if geometry_png:
        parts.append("<h2>Geometry at the peak load</h2><p>Design (grey) and deformed (red, true scale, not magnified).</p>")
        parts.append(f"<img alt='geometry' src='data:image/png;base64,{base64.b64encode(geometry_png).decode('ascii')}'>")
    parts.append("<h2>Model hardpoints (design, mm)</h2><table><tr><th>point</th><th>X</th><th>Y</th><th>Z</th></tr>")
    for k, v in model.hardpoints.items():
        parts.append(f"<tr><td>{html.escape(k)}</td><td>{v[0]:g}</td><td>{v[1]:g}</td><td>{v[2]:g}</td></tr>")
    parts.append("</table>")
    parts.append("<h2>Sequence</h2><pre>" + html.escape(sequence_text or "") + "</pre>")
    per = (s.get("solver") or {}).get("per_step", [])
    parts.append(f"<details><summary>Solver statistics per step ({len(per)})</summary><table><tr><th>step</th>"
                 "<th>label</th><th>converged</th><th>iterations</th><th>substeps</th><th>residual N</th>"
                 "<th>residual N*mm</th><th>ms</th></tr>")
    for p in per:
        parts.append(f"<tr><td>{p['step']}</td><td>{html.escape(p['label'])}</td><td>{p['converged']}</td>"
                     f"<td>{p['iterations']}</td><td>{p['substeps']}</td><td>{_num(p['residual_N'], 3)}</td>"
                     f"<td>{_num(p['residual_Nmm'], 3)}</td><td>{_num(p['solve_ms'], 4)}</td></tr>")
    parts.append("</table></details>")
    allnotes = list(s.get("notes") or []) + list(notes)
    if allnotes:
        parts.append("<h2>Notes</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in allnotes) + "</ul>")
    parts.append("</body></html>\n")
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(parts), encoding="utf-8")
    tmp.replace(path)
    return path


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


class ReportSink:
    """Collects the rows; on close writes ``summary.json``, ``plots/*.png`` and ``report.html``.

    With ``csv_path`` the rows are read back from that CSV at close (close this sink after the
    CSV sink), so ``summary.json`` is always what the CSV rows rebuild.

    ``plots=False`` skips the plots and the report (summary only). Plot or report failures do not
    lose the summary: they are recorded in :attr:`notes` and in the report if it can be written.
    """

    def __init__(self, run_dir, *, model, sequence, meta, plots=True, csv_path=None):
        self.run_dir = Path(run_dir)
        self.csv_path = Path(csv_path) if csv_path is not None else None
        self.model = model
        self.sequence = sequence
        self.meta = meta
        self.plots = plots
        self.rows = []
        self._peak = None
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

    def open(self):
        self._open = True
        planned = [st.inputs for st in self.sequence.steps()]
        self._peak = _PeakTracker(planned, self.meta["sequence"]["base"])

    def write(self, step):
        if self.csv_path is None:  # otherwise the rows are read back from results.csv at close
            self.rows.append(row_of(step))
        self._peak.offer(step)

    def close(self):
        if not self._open:
            return
        self._open = False
        if self.csv_path is not None:
            # the truth is what results.csv holds (a run interrupted between two sinks' writes
            # must not give a summary that the CSV rows do not rebuild)
            for p in (self.csv_path, self.csv_path.with_name(self.csv_path.name + ".partial")):
                if p.is_file():
                    self.rows = read_csv(p)
                    break
        self.summary = summary_from_rows(self.rows, self.meta)
        self.files["summary"] = write_summary(self.run_dir / "summary.json", self.summary)
        if not self.plots:
            return
        plot_paths = []
        try:
            plot_paths = write_plots(self.rows, self.meta, self.run_dir / "plots")
        except Exception as e:  # noqa: BLE001 - a plot must never lose the run's results
            self.notes.append(f"plots failed: {type(e).__name__}: {e}")
        geo = None
        try:
            peak = self._peak.best if self._peak is not None else None
            title = f"{self.model.name}: design and step {peak.label}" if peak is not None else self.model.name
            geo = draw_geometry_png(self.model, peak, title)
        except Exception as e:  # noqa: BLE001
            self.notes.append(f"3D drawing failed: {type(e).__name__}: {e}")
        self.files["plots"] = plot_paths
        self.files["report"] = write_report(self.run_dir / "report.html", model=self.model,
                                            sequence_text=self.sequence.text, summary=self.summary,
                                            plots=plot_paths, geometry_png=geo, notes=self.notes)


__all__ = ["write_plots", "write_report", "draw_geometry_png", "ReportSink", "grid_of"]
