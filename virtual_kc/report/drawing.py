"""The deformed geometry drawn for the report: an isometric and three orthographic views of the hardpoints, links and wheel at a step, deflections magnified (matplotlib, on first use)."""
from __future__ import annotations

import io
import math
import numpy as np
from ..analysis.geometry import design_hardpoints, links, wheel_circle
from .plots import DPI, FIT_COLOUR, figure_classes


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
    Figure, Canvas = figure_classes()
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
                circ = proj(np.vstack([wheel_circle(cw, Rw, radius_mm), np.full((1, 3), np.nan), cw[None, :]]))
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
