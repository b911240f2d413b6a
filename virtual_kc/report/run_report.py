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
from pathlib import Path


from ..sinks.side_process import SideProcessError
from ..kc.rows import SummaryBuilder, iter_csv, row_of, write_summary, write_text_parts
from . import axle_report
from .drawing import draw_geometry_png, geometry_scene, magnification, render_geometry_png
from .loops_report import loops_table
from .plots import DPI, PlotData, figure_classes, grid_of, write_plots


# ------------------------------------------------------------------------------------------------
# HTML
# ------------------------------------------------------------------------------------------------
REPORT_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px}
th{background:#eee}pre{background:#f6f6f6;padding:1em;overflow:auto;font-size:12px}
img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}.bad{color:#b00;font-weight:bold}.ok{color:#070}"""


def html_number(v, p=6):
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
            rows.append(f"<tr><td>{html.escape(key)}</td><td>{html.escape(grp)}</td><td>{html_number(sub.get('value'))}</td>"
                        f"<td>{html.escape(e['unit'])}</td><td>{html_number(sub.get('r2'), 6)}</td>"
                        f"<td>{sub.get('n_points', '')}</td><td>{html.escape(win)}</td>"
                        f"<td>{html.escape(e['definition'])}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def _design_geometry_table(summary) -> str:
    """The model's geometry metrics at the design position (``summary["model"]["design_geometry"]``)."""
    g = (summary.get("model") or {}).get("design_geometry")
    if not g:
        return ""
    inf = g.get("infinite") or {}
    kin, kin_inf = g.get("kinematic") or {}, g.get("kinematic_infinite") or {}

    def cell(k, v, infinite):
        return (('&minus;' if infinite[k] == '-' else '') + '∞') if k in infinite else html_number(v, 6)

    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{cell(k, v, inf)}</td>"
                   f"<td>{cell(k, kin[k], kin_inf) if k in kin else ''}</td></tr>" for k, v in g["values"].items())
    spin = (f"spin axis: {html.escape(g['spin_axis'])} (docs/model_format.md); " if g.get("spin_axis") else "")
    return (f"<h2>Geometry at the design position</h2><p>steering axis: {html.escape(g['steering_axis'])}; "
            f"{spin}definitions and signs in docs/geometry_metrics.md. The instant centres as the rig measures "
            "them (with the bushings' and trackrod's compliance under the bump force) and with rigid links (the "
            "linkage's kinematic ones, a hand construction's)</p><table><tr><th>metric</th><th>value</th>"
            "<th>rigid links</th></tr>" + rows + "</table>")


def _axle_tables(summary) -> str:
    """An axle's own results: the anti-roll bars' effective against ideal share of the roll
    stiffness, Ackermann, and the wheel-centre compliance matrix at design."""
    mod = summary.get("model") or {}
    if not mod.get("wheels"):
        return ""
    out = ["<h2>Axle</h2><p>wheels: " + ", ".join(f"{html.escape(w['name'])} ({w['side']})" for w in mod["wheels"])
           + "; anti-roll bars: " + (", ".join(html.escape(b) for b in mod.get("anti_roll_bars", [])) or "none")
           + "".join(f"; beam {html.escape(b['name'])} ({html.escape(' - '.join(b['connects']))}, "
                     f"{b['length_mm']:.0f} mm)" for b in mod.get("beams", []))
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
            out.append(f"<tr><td>{html.escape(bar)}</td><td>{html_number(d['rate_Nm_per_deg'], 4)}</td>"
                       f"<td>{html_number(d['ideal_roll_stiffness_Nm_per_deg'], 5)}</td><td>{html_number(eff, 5)}</td>"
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
            out.append(f"<tr><td>{t['rack_mm']:g}</td><td>{t['turn']}</td><td>{html_number(t.get('inner_deg'), 5)}</td>"
                       f"<td>{html_number(t.get('outer_deg'), 5)}</td><td>{html_number(t.get('ideal_inner_deg'), 5)}</td>"
                       f"<td>{'&ndash;' if pct is None else f'{pct:.1f} %'}</td><td>{html_number(t.get('toe_error_deg'), 4)}</td></tr>")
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
           f"</title><style>{REPORT_CSS}</style></head><body>")
    yield f"<h1>virtual_kc run: {html.escape(seq.get('name', ''))}</h1>"
    yield f"<p>{html.escape(seq.get('description', ''))}</p>"
    yield axle_report.figures_table(s)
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
           f"<tr><th>solver</th><td>total {html_number((s.get('solver') or {}).get('total_solve_ms'), 4)} ms, "
           f"max {html_number((s.get('solver') or {}).get('max_iterations'))} iterations per step</td></tr></table>")
    if st.get("failures"):
        yield "<h2>Failed steps</h2><table><tr><th>step</th><th>label</th><th>load fraction</th><th>message</th></tr>"
        for f in st["failures"]:
            yield (f"<tr><td>{f['step']}</td><td>{html.escape(f['label'])}</td><td>{html_number(f.get('load_fraction'))}"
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
    yield axle_report.breakdown_tables(s)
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
               f"<td>{p['iterations']}</td><td>{p['substeps']}</td><td>{html_number(p['residual_N'], 3)}</td>"
               f"<td>{html_number(p['residual_Nmm'], 3)}</td><td>{html_number(p['solve_ms'], 4)}</td></tr>")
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
    Figure, Canvas = figure_classes()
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
