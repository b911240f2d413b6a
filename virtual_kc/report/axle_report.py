"""The report's axle figures: the rig-named axle figures table, the wheel rate and roll stiffness
broken down by element (a table and a bar chart, :mod:`virtual_kc.analysis.breakdown`) and the
wheel rate against travel. Plain functions of ``summary.json`` (tables) and of the run's rows
(plots, drawn on the run report's canvas); docs/axles.md, "Axle figures", gives names and signs."""
from __future__ import annotations

import html

import numpy as np

FIGURES = ("roll_stiffness_Nm_per_deg", "axle_roll_steer_deg_per_deg", "axle_roll_camber_body_deg_per_deg",
           "axle_roll_camber_ground_deg_per_deg", "axle_roll_track_change_mm_per_deg",
           "axle_lateral_steer_deg_per_kN", "steering_lateral_steer_deg_per_kN", "rack_lateral_compliance_mm_per_kN",
           "steering_compliance_deg_per_100Nm", "steering_ratio_deg_per_deg")


def _num(v, p=5):
    return "&ndash;" if v is None else f"{v:.{p}g}"


def figures_table(summary) -> str:
    """The axle figures of the run (those it reports), with the breakdown's totals: the report's
    first table on an axle run that has any; "" otherwise."""
    g = summary.get("gradients") or {}
    bd = (summary.get("model") or {}).get("breakdown_design") or {}
    rows = []
    for key in FIGURES:
        e = g.get(key)
        if e is None:
            continue
        pos = f" ({e['axle_position']} axle)" if e.get("axle_position") else ""
        rows.append(f"<tr><th>{html.escape(key)}</th><td>{_num(e.get('value'))}</td><td>{html.escape(e['unit'])}</td>"
                    f"<td>{html.escape(e['definition'] + pos)}</td></tr>")
    st = (summary.get("model") or {}).get("steering")
    if st and any(k.startswith(("steering_", "rack_")) for k in g):
        rows.append(f"<tr><th>steering system (design)</th><td>{_num(st.get('kinematic_ratio'), 4)}</td><td>:1</td>"
                    f"<td>kinematic overall ratio (360 / c) / G: c-factor {_num(st['c_factor_mm_per_rev'], 4)} mm/rev, "
                    f"G = {_num(st.get('rack_steer_gain_deg_per_mm'), 4)} deg of mean road-wheel steer per mm of rack; "
                    f"gear rate {_num(st['gear_rate_N_per_mm'], 5)} N/mm (torsion bar and column in series, "
                    f"{_num(st['series_Nm_per_deg'], 4)} N*m/deg{', with assist' if st.get('assist') else ''})</td></tr>")
    for name, b in bd.items():
        rows.append(f"<tr><th>{html.escape(name)} at design (tangent)</th><td>{_num(b['total'])}</td>"
                    f"<td>{html.escape(b['unit'])}</td><td>of which springs {_num(b['groups'].get('springs', 0.0), 4)}, "
                    f"anti-roll bars {_num(b['groups'].get('anti-roll bars', 0.0), 4)}, "
                    + (f"beams {_num(b['groups']['beams'], 4)}, " if "beams" in b["groups"] else "")
                    + "parasitic "
                    f"{_num(b['parasitic'], 4)} (bushings, links, preload geometry)</td></tr>")
    if not rows:
        return ""
    return ("<h2>Axle figures</h2><p>Rig names and signs: docs/axles.md, \"Axle figures\" (ISO 8855, with the SAE "
            "J670 equivalents); a steering system's: docs/steering.md.</p><table><tr><th>figure</th><th>value</th>"
            "<th>unit</th><th>definition</th></tr>" + "".join(rows) + "</table>" + steering_note(g))


def steering_note(g) -> str:
    """The sentence that explains a parallel lateral test's steer on an axle with a steering system:
    how much of it the steering compliance (the rack's travel) gives, which opposed loading lacks."""
    tot, share = g.get("axle_lateral_steer_deg_per_kN"), g.get("steering_lateral_steer_deg_per_kN")
    if not tot or not share or tot.get("value") is None or share.get("value") is None:
        return ""
    rack = (g.get("rack_lateral_compliance_mm_per_kN") or {}).get("value")
    moved = f" (the rack moves {_num(rack, 4)} mm/kN)" if rack is not None else ""
    rest = tot["value"] - share["value"]
    return (f"<p><b>Steering compliance.</b> Of the axle's lateral steer, {_num(tot['value'], 4)} deg/kN, the "
            f"steering system gives {_num(share['value'], 4)} deg/kN{moved}: in parallel loading both trackrods "
            "push the rack the same way, so it slides against the torsion bar, column and housing mounts. In "
            "opposed loading (lateral_opposed) their forces on the rack cancel, the rack stays and only the "
            f"corners' own compliance steer remains, about {_num(rest, 4)} deg/kN: the difference between the two "
            "tests is the steering compliance.</p>")


def breakdown_tables(summary) -> str:
    """Each breakdown of ``model.breakdown_design``: groups, then every element, as a table."""
    bd = (summary.get("model") or {}).get("breakdown_design") or {}
    out = []
    for name, b in bd.items():
        u, tot = b["unit"], b["total"]
        out.append(f"<h3>{html.escape(name)} by element (design position, {u})</h3><p>Each element's energy term "
                   "(d force / dx)(d deflection / dx) along the motion; the preload geometry term is what the "
                   "loads the elements already carry add as the linkage turns. The shares sum to the total.</p>"
                   "<table><tr><th>share</th><th>value</th><th>of the total</th></tr>")
        items = list(b["groups"].items()) + [("preload geometry", b["preload_geometry"]), ("total", tot)]
        for k, v in items:
            out.append(f"<tr><th>{html.escape(k)}</th><td>{_num(v)}</td>"
                       f"<td>{100 * v / tot if tot else float('nan'):.1f} %</td></tr>")
        out.append("</table><details><summary>every element</summary><table><tr><th>element</th><th>kind</th>"
                   "<th>value</th></tr>")
        for k, e in sorted(b["elements"].items(), key=lambda kv: -abs(kv[1]["value"])):
            out.append(f"<tr><td>{html.escape(k)}</td><td>{e['kind']}</td><td>{_num(e['value'])}</td></tr>")
        out.append("</table></details>")
    return "".join(out)


def breakdown_plot(cv, meta, plot_dir):
    """A bar chart of each breakdown's shares (``plots/breakdown.png``), or None without one."""
    bd = (meta.get("model") or {}).get("breakdown_design") or {}
    if not bd:
        return None
    fig, axes = cv.grid(1, len(bd), 11, 3.8)  # 11 inches wide, as every plot of the report
    for ax, (name, b) in zip(axes.flat, bd.items()):
        labels = list(b["groups"]) + ["preload geometry", "total"]
        vals = list(b["groups"].values()) + [b["preload_geometry"], b["total"]]
        colours = ["steelblue"] * (len(vals) - 1) + ["0.3"]
        ax.barh(range(len(vals)), vals, color=colours)
        ax.set_yticks(range(len(vals)))
        ax.set_yticklabels(labels, fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel(b["unit"], fontsize=8)
        ax.set_title(f"{name} by element (design)", fontsize=9)
        ax.grid(alpha=0.3, axis="x")
    fig.subplots_adjust(left=0.18, right=0.98, bottom=0.15, top=0.9, wspace=0.5)
    return cv.save(plot_dir / "breakdown.png")


def wheel_rate_curve(cv, data, meta, plot_dir):
    """The wheel rate against wheel-centre travel (``plots/wheel_rate_curve.png``): the local slope
    d pad_force / d dZ between neighbouring steps of the loading branch, per wheel, when the run
    reports ``wheel_rate``; None otherwise. ``data``: the run report's plot data."""
    specs = [s for s in meta.get("gradients", []) if s["key"].endswith("wheel_rate_N_per_mm")]
    if not specs:
        return None
    fig, axes = cv.grid(1, 1, 11, 3.6)
    ax = axes[0, 0]
    drawn = False
    for s in specs:
        z, f = data.col(s["regressor"]), data.col(s["channel"])
        ph = [p for p in (meta.get("sequence") or {}).get("phases", []) if s["input"] in p["swept"]]
        for p in ph:
            idx = data.rows_of(p["name"], "up")
            if len(idx) < 3:
                idx = data.rows_of(p["name"])
            zz, ff = z[idx], f[idx]
            ok = np.isfinite(zz) & np.isfinite(ff)
            zz, ff = zz[ok], ff[ok]
            order = np.argsort(zz)
            zz, ff = zz[order], ff[order]
            keep = np.concatenate([[True], np.diff(zz) > 1e-9]) if len(zz) else np.zeros(0, bool)
            zz, ff = zz[keep], ff[keep]
            if len(zz) < 2:
                continue
            rate = np.diff(ff) / np.diff(zz)
            ax.plot(0.5 * (zz[1:] + zz[:-1]), rate, "o-", ms=3, label=s["key"].replace(".wheel_rate_N_per_mm", "")
                    if "." in s["key"] else "wheel rate")
            drawn = True
    if not drawn:
        cv.fig.clear()
        return None
    ax.set_xlabel("wheel-centre travel dZ (mm, bump +)", fontsize=8)
    ax.set_ylabel("wheel rate (N/mm)", fontsize=8)
    ax.set_title("wheel rate against travel (slope between neighbouring steps)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.15, top=0.9)
    return cv.save(plot_dir / "wheel_rate_curve.png")


__all__ = ["FIGURES", "figures_table", "breakdown_tables", "breakdown_plot", "wheel_rate_curve"]
