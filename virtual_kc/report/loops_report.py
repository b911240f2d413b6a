"""The report's hysteresis loops (:mod:`virtual_kc.kc.loops`): their table, and a plot of each
loop with arrows in the direction it runs (outgoing branch, then the return branch)."""
from __future__ import annotations

import html
import math

import numpy as np

UP_COLOUR, DOWN_COLOUR = "tab:blue", "tab:orange"


def _num(v, p=6):
    if v is None:
        return "&ndash;"
    return f"{v:.{p}g}" if isinstance(v, float) else html.escape(str(v))


def loops_table(summary) -> str:
    """The ``loops`` of a summary as an HTML section ("" when the run reports none)."""
    loops = summary.get("loops") or {}
    if not loops:
        return ""
    rows = ["<tr><th>loop (gradient)</th><th>mid-loop gradient</th><th>outgoing branch</th><th>return branch</th>"
            "<th>unit</th><th>width (return - outgoing)</th><th>at</th><th>friction force (N)</th>"
            "<th>energy per cycle (J)</th><th>cycles</th></tr>"]
    for key in sorted(loops):
        e = loops[key]
        sl = e.get("branch_slopes") or {}
        at = ", ".join(f"{k} = {v:g}" for k, v in (e.get("width_at") or {}).items())
        unit = e["channel"].rsplit("_", 1)[-1] if "_" in e["channel"] else ""
        rows.append(f"<tr><td>{html.escape(key)}</td><td>{_num(e.get('mid_loop_gradient'))}</td>"
                    f"<td>{_num(sl.get('up'))}</td><td>{_num(sl.get('down'))}</td><td>{html.escape(e['unit'])}</td>"
                    f"<td>{_num(e.get('width'))} {html.escape(unit)}</td><td>{html.escape(at)}</td>"
                    f"<td>{_num(e.get('friction_force_N'))}</td><td>{_num(e.get('energy_per_cycle_J'))}</td>"
                    f"<td>{e.get('cycles', '')}</td></tr>")
    return ("<h2>Hysteresis loops</h2><p>The model has friction elements: loading and unloading differ and the "
            "results depend on the path (docs/hysteresis.md). Per gradient, of the last complete cycle: each "
            "branch's slope over the fit window, their mean (the mid-loop gradient), the width of the loop at the "
            "driving input's base value and, for a force against a displacement, the friction force (half the "
            "force difference at design height) and the energy dissipated per cycle (the loop's area).</p><table>"
            + "".join(rows) + "</table>")


def _arrows(ax, x, y, colour):
    """Arrows along a branch in the direction it runs (three, spread along its length)."""
    n = len(x)
    if n < 2:
        return
    for i in sorted({max(0, min(n - 2, int(round(f * (n - 1))))) for f in (0.2, 0.5, 0.8)}):
        if x[i + 1] == x[i] and y[i + 1] == y[i]:
            continue
        ax.annotate("", xy=(x[i + 1], y[i + 1]), xytext=(x[i], y[i]),
                    arrowprops=dict(arrowstyle="-|>", color=colour, lw=1.2, mutation_scale=12))


def loop_plot(cv, data, meta, loops, plot_dir):
    """One panel per loop of the run: the rows of each up-and-down phase, outgoing branch solid,
    return branch dashed, arrows in the direction of travel. Returns the PNG's path or None."""
    specs = [s for s in meta.get("loops", []) if data.has(s["channel"]) and data.has(s["regressor"])]
    phases = [ph["name"] for ph in (meta.get("sequence") or {}).get("phases", []) if ph.get("up_down")]
    if not specs or not phases:
        return None
    n = len(specs)
    nc = min(3, n)
    nr = math.ceil(n / nc)
    fig, axes = cv.grid(nr, nc, max(11.0, 3.8 * nc), 3.2 * nr + 0.4)
    for ax, spec in zip(axes.flat, specs):
        for ph in phases:
            for d, colour, ls in (("up", UP_COLOUR, "-"), ("down", DOWN_COLOUR, "--")):
                idx = data.rows_of(ph, d)
                if d == "down":  # the return starts where the outgoing branch ended
                    up = data.rows_of(ph, "up")
                    idx = np.concatenate([up[-1:], idx]) if len(up) else idx
                x = spec["regressor_sign"] * data.col(spec["regressor"], idx)
                y = spec["channel_sign"] * data.col(spec["channel"], idx)
                ax.plot(x, y, ls, color=colour, lw=1.2, label=("outgoing" if d == "up" else "return")
                        if ph == phases[0] else None)
                _arrows(ax, x, y, colour)
        e = (loops or {}).get(spec["key"]) or {}
        title = spec["key"]
        if e.get("friction_force_N") is not None:
            title += f"\nfriction {e['friction_force_N']:.4g} N, {e.get('energy_per_cycle_J', 0.0):.4g} J/cycle"
        elif e.get("width") is not None:
            title += f"\nwidth {e['width']:.4g} at {spec['input']} = {spec['window']['centre']:g}"
        ax.set_title(title, fontsize=8)
        sx = "-" if spec["regressor_sign"] < 0 else ""
        sy = "-" if spec["channel_sign"] < 0 else ""
        ax.set_xlabel(f"{sx}{spec['regressor']}", fontsize=8)
        ax.set_ylabel(f"{sy}{spec['channel']}", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper left")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.12, top=1 - 0.6 / fig.get_figheight(), wspace=0.35,
                        hspace=0.7)
    return cv.save(plot_dir / "loops.png")


__all__ = ["loops_table", "loop_plot"]
