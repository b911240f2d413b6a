"""``report.html`` of ``virtual-kc modes``: the mode table, a picture of each of the first modes and,
along a sequence, the frequencies against the swept input (the style of :mod:`virtual_kc.report.run_report`)."""
from __future__ import annotations

import base64
import html
import io

import numpy as np

from ..analysis.modes import CARRIER_MEANING, mode_motion
from .run_report import REPORT_CSS, html_number
from .plots import DPI, FIT_COLOUR, figure_classes
from .drawing import geometry_scene, render_geometry_png
from ..kc.rows import write_text_parts


def mode_scene(mr, i: int) -> dict:
    """A :func:`geometry_scene` of mode i: the equilibrium (grey) and the linearised shape at plus
    (red) and minus (blue) the amplitude of :func:`~virtual_kc.analysis.modes.mode_motion`."""

    scene = geometry_scene(mr.model, None)
    mo = mode_motion(mr, i)
    shapes = []
    for lab, s, col, lw in (("equilibrium", 0.0, "0.5", 1.6), ("mode, +", 1.0, FIT_COLOUR, 2.2),
                            ("mode, -", -1.0, "tab:blue", 1.2)):
        hp, c, R = mo.at(s)
        shapes.append((lab, hp, col, lw, R, c))
    scene.update(shapes=shapes, has_step=True, exaggerate=1.0, load=None)
    return scene


def mode_png(mr, i: int) -> bytes:
    title = f"mode {i + 1}: {mr.frequencies_Hz[i]:.4g} Hz, {mr.descriptions[i]}"
    return render_geometry_png(mode_scene(mr, i), title)


def _swept_input(track):
    """The input that varies most along the steps (its name), or None."""
    ok = [t for t in track if t.get("converged")]
    best, span = None, 0.0
    for k in (ok[0]["inputs"] if ok else {}):
        v = np.array([float(t["inputs"][k]) for t in ok])
        s = float(v.max() - v.min()) if len(v) else 0.0
        if s > span:
            best, span = k, s
    return best


def tracking_png(track, n_lowest: int = 6) -> bytes:
    """Frequencies against the swept input: per direction of the wheel carrier the mode with the most
    kinetic energy in it (coloured), and the n lowest frequencies (grey), loading and unloading."""
    Figure, Canvas = figure_classes()
    fig = Figure(figsize=(10, 5.5), dpi=DPI)
    Canvas(fig)
    ax = fig.subplots()
    ok = [t for t in track if t.get("converged")]
    key = _swept_input(track)
    x = np.array([float(t["inputs"][key]) for t in ok]) if key else np.arange(len(ok), dtype=float)
    F = np.array([t["frequencies_Hz"][:n_lowest] for t in ok])
    for j in range(F.shape[1]):
        ax.plot(x, F[:, j], color="0.75", lw=0.8, marker=".", ms=3, label="n-th lowest frequency" if j == 0 else None)
    for name in CARRIER_MEANING.values():
        ax.plot(x, [t["carrier_modes_Hz"][name] for t in ok], lw=1.6, marker="o", ms=3, label=f"{name} mode")
    ax.set_xlabel(key or "step")
    ax.set_ylabel("frequency Hz")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.12), frameon=False)
    fig.subplots_adjust(bottom=0.25)
    ax.set_title("natural frequencies along the sequence (wheel-carrier modes: the mode with the largest kinetic "
                 "energy in that direction)", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _img(png: bytes, alt: str) -> str:
    return f"<div><img alt='{html.escape(alt)}' src='data:image/png;base64,{base64.b64encode(png).decode('ascii')}'></div>"


def _parts(mr, summary, n_report, track, sequence):
    model = mr.model
    eq = summary["equilibrium"]
    yield (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>virtual_kc modes: {html.escape(model.name)}"
           f"</title><style>{REPORT_CSS}</style></head><body>")
    yield f"<h1>virtual_kc modes: {html.escape(model.name)}</h1>"
    where = html.escape(eq["label"]) + (f" of sequence {html.escape(sequence.name)}" if sequence is not None else "")
    inputs = ", ".join(f"{html.escape(k)} = {v:g}" for k, v in eq["inputs"].items() if v)
    yield ("<table>"
           f"<tr><th>model</th><td>{html.escape(model.name)} ({model.n_unknowns} unknowns, "
           f"{html.escape(model.side)} wheel)</td></tr>"
           f"<tr><th>equilibrium</th><td>{where}: {inputs or 'nothing applied but the preloads'}</td></tr>"
           f"<tr><th>modes</th><td>{mr.n_modes} (massless unknowns condensed: {len(mr.massless)})</td></tr>"
           f"<tr><th>K asymmetry</th><td>{mr.asymmetry:.3g} (frequencies with the full non-symmetric K differ "
           f"by at most {100 * mr.nonsymmetric_shift:.3g} % in w²)</td></tr>"
           f"<tr><th>tyre</th><td>{'none (wheel free)' if mr.tyre_rate_N_per_mm is None else f'{mr.tyre_rate_N_per_mm:g} N/mm'}"
           f"</td></tr><tr><th>computed in</th><td>{mr.compute_ms:.3g} ms</td></tr></table>")
    yield f"<p>{html.escape(summary['assumptions'])}</p>"
    for w in (summary.get("checks") or {}).get("warnings", []):
        yield f"<p style='color:#b00'><b>Warning:</b> {html.escape(w)}</p>"
    yield ("<h2>Modes</h2><table><tr><th>mode</th><th>frequency Hz</th><th>description (kinetic energy)</th>"
           "<th>strain energy, largest shares</th><th>geometric stiffness share</th></tr>")
    for i in range(mr.n_modes):
        se = np.argsort(-mr.strain[i])[:3]
        st = ", ".join(f"{html.escape(mr.strain_labels[j])} {100 * mr.strain[i, j]:.0f} %" for j in se
                       if mr.strain[i, j] >= 0.01)
        yield (f"<tr><td>{i + 1}</td><td>{html_number(float(mr.frequencies_Hz[i]), 5)}</td>"
               f"<td>{html.escape(mr.descriptions[i])}</td><td>{st}</td><td>{100 * mr.geometric[i]:.1f} %</td></tr>")
    yield "</table>"
    if track:
        yield "<h2>Along the sequence</h2>"
        yield _img(tracking_png(track, n_report), "frequencies along the sequence")
    yield ("<h2>Mode shapes</h2><p>Equilibrium (grey) and the mode shape, linearised, at plus (red) and minus (blue) an "
           "amplitude that makes its largest hardpoint motion 5 % of the suspension's size (a mode shape has no "
           "size of its own).</p>")
    for i in range(min(n_report, mr.n_modes)):
        yield _img(mode_png(mr, i), f"mode {i + 1}")
    yield "</body></html>\n"


def write_modes_report(path, mr, summary, *, n_report=6, track=None, sequence=None):
    return write_text_parts(path, _parts(mr, summary, n_report, track, sequence))
