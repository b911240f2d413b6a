"""What a study reports: response statistics, sensitivities, summary.json, the report and plots.

- statistics per response over the converged variants: mean, standard deviation, min, max and
  the 1, 5, 25, 50, 75, 95, 99 % percentiles, with the nominal variant's value;
- standardised regression coefficients (SRC): the least-squares slopes of the standardised
  response on the standardised factors, with the R² of that linear model (SRC² sums to R² for
  independent factors; a low R² says the response is not linear in the factors);
- Sobol indices (first order S1 and total ST) when the design is ``saltelli``: the estimators of
  Saltelli et al. 2010 (S1) and Jansen 1999 (ST), as SALib computes them, over the base points
  whose d + 2 variants all converged;
- ``plots/tornado.png`` (SRC per factor and response, largest first) and
  ``plots/scatter_matrix.png`` (responses against each other, histograms on the diagonal).
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

PERCENTILES = (1, 5, 25, 50, 75, 95, 99)
TORNADO_FACTORS = 12
SCATTER_POINTS = 3000


def _f(v):
    v = float(v)
    return v if math.isfinite(v) else None


def response_stats(y: np.ndarray) -> dict:
    y = y[np.isfinite(y)]
    if not len(y):
        return {"n": 0}
    pct = np.percentile(y, PERCENTILES)
    return {"n": int(len(y)), "mean": _f(y.mean()), "std": _f(y.std(ddof=1)) if len(y) > 1 else None,
            "min": _f(y.min()), "max": _f(y.max()),
            "percentiles": {f"p{p}": _f(v) for p, v in zip(PERCENTILES, pct)}}


def src(X: np.ndarray, y: np.ndarray):
    """Standardised regression coefficients of y on the columns of X, and the fit's R².
    Columns without spread get None."""
    ok = np.isfinite(y) & np.all(np.isfinite(X), axis=1)
    X, y = X[ok], y[ok]
    d = X.shape[1]
    out = [None] * d
    if len(y) < 3 or not y.std() > 0:
        return out, None
    sx = X.std(axis=0)
    live = np.flatnonzero(sx > 0)
    if len(live) == 0 or len(y) <= len(live):
        return out, None
    Z = (X[:, live] - X[:, live].mean(axis=0)) / sx[live]
    zy = (y - y.mean()) / y.std()
    A = np.column_stack([np.ones(len(zy)), Z])
    coef, *_ = np.linalg.lstsq(A, zy, rcond=None)
    r2 = 1.0 - float(np.sum((zy - A @ coef) ** 2) / np.sum(zy ** 2))
    for i, c in zip(live, coef[1:]):
        out[i] = float(c)
    return out, r2


def sobol_indices(y: np.ndarray, d: int) -> dict:
    """S1 and ST from a Saltelli design (rows per base point: A, AB_1..AB_d, B)."""
    Y = y.reshape(-1, d + 2)
    Y = Y[np.all(np.isfinite(Y), axis=1)]
    if len(Y) < 2:
        return {"n_base": int(len(Y)), "S1": [None] * d, "ST": [None] * d}
    fA, fAB, fB = Y[:, 0], Y[:, 1:d + 1], Y[:, d + 1]
    V = np.var(np.concatenate([fA, fB]))
    if not V > 0:
        return {"n_base": int(len(Y)), "S1": [None] * d, "ST": [None] * d}
    S1 = [float(np.mean(fB * (fAB[:, i] - fA)) / V) for i in range(d)]
    ST = [float(0.5 * np.mean((fA - fAB[:, i]) ** 2) / V) for i in range(d)]
    return {"n_base": int(len(Y)), "S1": S1, "ST": ST}


def analyse(study, data: dict, nominal: dict) -> dict:
    n = len(data.get("variant", []))
    conv = np.asarray(data.get("converged", np.zeros(0, bool)), bool)
    fnames = [f.name for f in study.factors]
    X = np.column_stack([data[f] for f in fnames]) if n else np.zeros((0, len(fnames)))
    failures = []
    if n:
        for i in np.flatnonzero(~conv)[:20]:
            failures.append({"variant": int(data["variant"][i]), "message": str(data["message"][i])})
    out = {
        "format": "virtual_kc.study_summary/1", "study": study.name, "description": study.description,
        "file": study.file, "model": study.model.name, "model_file": study.model.file,
        "design": {"type": study.design.kind, "samples": study.design.samples, "seed": study.design.seed,
                   **({"distribution": study.design.distribution, "sigmas": study.design.sigmas}
                      if study.design.kind == "monte_carlo" else {}),
                   **({"levels": study.design.levels} if study.design.kind in ("full_factorial", "one_at_a_time")
                      else {})},
        "variants": {"total": n, "converged": int(conv.sum()), "not_converged": int(n - conv.sum()),
                     "complete": bool(n and np.array_equal(data["variant"], np.arange(n))),
                     "failures": failures},
        "factors": [{"name": f.name, "kind": f.kind, "target": list(f.target), "nominal": f.nominal,
                     "low": f.low, "high": f.high, "unit": _unit(f)} for f in study.factors],
        "nominal": {"converged": bool(nominal["converged"][0]), "message": nominal["message"][0],
                    "responses": {r.name: _f(nominal[r.name][0]) for r in study.responses}},
        "responses": {},
    }
    for r in study.responses:
        y = np.asarray(data[r.name], float) if n else np.zeros(0)
        yc = np.where(conv, y, np.nan)
        entry = {"unit": r.unit, "source": ({"gradient": r.gradient} if r.gradient else
                                             {"channel": r.channel, "step": r.step}),
                 "sequence": study.evaluations[r.evaluation].sequence.name,
                 "nominal": out["nominal"]["responses"][r.name], "stats": response_stats(yc)}
        coefs, r2 = src(X, yc) if n else ([None] * len(fnames), None)
        entry["src"] = dict(zip(fnames, coefs))
        entry["src_r2"] = r2
        if study.design.kind == "saltelli" and n:
            s = sobol_indices(yc, len(fnames))
            entry["sobol"] = {"n_base": s["n_base"], "S1": dict(zip(fnames, s["S1"])),
                              "ST": dict(zip(fnames, s["ST"]))}
        out["responses"][r.name] = entry
    return out


def _unit(f) -> str:
    return {"hardpoint": "mm", "rod_preload": "N"}.get(f.kind, "1")


def write_outputs(out_dir, study, data: dict, summary: dict, plots: bool = True) -> None:
    from ..kc.rows import write_text_parts
    out_dir = Path(out_dir)
    files = {"summary": "summary.json", "dataset": "variants/"}
    if plots and summary["variants"]["total"]:
        (out_dir / "plots").mkdir(exist_ok=True)
        files["tornado"] = "plots/tornado.png"
        files["scatter_matrix"] = "plots/scatter_matrix.png"
        _tornado(out_dir / files["tornado"], study, summary)
        _scatter_matrix(out_dir / files["scatter_matrix"], study, data)
        files["report"] = "report.html"
        write_text_parts(out_dir / "report.html", [_report_html(study, summary, files)])
    summary["files"] = files
    write_text_parts(out_dir / "summary.json", [json.dumps(summary, indent=2, allow_nan=False) + "\n"])


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _tornado(path, study, summary):
    plt = _mpl()
    names = [r.name for r in study.responses]
    ncol = min(3, len(names))
    nrow = math.ceil(len(names) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.2 * ncol, 0.35 * TORNADO_FACTORS * nrow + 1.2 * nrow),
                             squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        e = summary["responses"][name]
        items = [(k, v) for k, v in e["src"].items() if v is not None]
        items.sort(key=lambda kv: -abs(kv[1]))
        items = items[:TORNADO_FACTORS][::-1]
        if items:
            ax.barh([k for k, _ in items], [v for _, v in items],
                    color=["tab:red" if v > 0 else "tab:blue" for _, v in items])
        ax.axvline(0, color="k", lw=0.8)
        r2 = e.get("src_r2")
        ax.set_title(f"{name}\nSRC (R² {r2:.3f})" if r2 is not None else name, fontsize=9)
        ax.tick_params(labelsize=8)
        ax.set_xlabel("standardised regression coefficient", fontsize=8)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(f"{study.name}: sensitivities (largest {TORNADO_FACTORS} factors)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _scatter_matrix(path, study, data):
    plt = _mpl()
    names = [r.name for r in study.responses]
    conv = np.asarray(data["converged"], bool)
    Y = np.column_stack([np.asarray(data[n], float)[conv] for n in names]) if conv.any() else np.zeros((0, len(names)))
    Y = Y[np.all(np.isfinite(Y), axis=1)]
    if len(Y) > SCATTER_POINTS:  # an evenly spaced subset, reproducible
        Y = Y[np.linspace(0, len(Y) - 1, SCATTER_POINTS).astype(int)]
    k = len(names)
    fig, axes = plt.subplots(k, k, figsize=(2.2 * k + 0.5, 2.2 * k + 0.5), squeeze=False)
    for i in range(k):
        for j in range(k):
            ax = axes[i, j]
            if len(Y):
                if i == j:
                    ax.hist(Y[:, i], bins=30, color="tab:gray")
                else:
                    ax.scatter(Y[:, j], Y[:, i], s=2, alpha=0.4, color="tab:blue", linewidths=0)
            ax.tick_params(labelsize=6)
            if i == k - 1:
                ax.set_xlabel(names[j], fontsize=7)
            if j == 0:
                ax.set_ylabel(names[i], fontsize=7)
    fig.suptitle(f"{study.name}: responses ({len(Y)} converged variants shown)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _report_html(study, s, files) -> str:
    esc = html.escape

    def num(v):
        return "-" if v is None else f"{v:.5g}"
    rows = []
    for name, e in s["responses"].items():
        st = e["stats"]
        p = st.get("percentiles", {})
        rows.append("<tr>" + "".join(f"<td>{esc(str(x))}</td>" for x in (
            name, e["unit"], num(e["nominal"]), num(st.get("mean")), num(st.get("std")), num(p.get("p5")),
            num(p.get("p50")), num(p.get("p95")), num(st.get("min")), num(st.get("max")), st.get("n", 0),
            num(e["src_r2"]))) + "</tr>")
    sens = []
    for name, e in s["responses"].items():
        top = sorted(((k, v) for k, v in e["src"].items() if v is not None), key=lambda kv: -abs(kv[1]))[:6]
        txt = ", ".join(f"{esc(k)} {v:+.3f}" for k, v in top)
        if "sobol" in e:
            s1 = sorted(((k, v) for k, v in e["sobol"]["S1"].items() if v is not None), key=lambda kv: -kv[1])[:4]
            txt += "<br>Sobol S1: " + ", ".join(f"{esc(k)} {v:.3f}" for k, v in s1)
        sens.append(f"<tr><td>{esc(name)}</td><td>{txt}</td></tr>")
    v = s["variants"]
    fails = "".join(f"<li>variant {f['variant']}: {esc(f['message'])}</li>" for f in v["failures"])
    eng = s.get("engine", {})
    trim = ("<p>--set (every sequence that has the name): "
            + esc(", ".join(f"{o['name']}={o['value']}" for o in s["overrides"])) + "</p>") if s.get("overrides") else ""
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{esc(study.name)}: virtual_kc study</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1200px}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px;font-size:13px}}th{{background:#eee}}</style></head><body>
<h1>Study {esc(study.name)}</h1>
<p>{esc(study.description)}</p>
<p>Model <b>{esc(s['model'])}</b> ({esc(s['model_file'])}); design <b>{esc(s['design']['type'])}</b>,
{v['total']} variants, {v['converged']} converged; {len(s['factors'])} factors; backend
{esc(str(eng.get('backend', '')))}, {eng.get('chunks', '')} chunks of {eng.get('chunk_size', '')}.
Dataset: <code>variants/*.parquet</code> (one file per chunk).</p>{trim}
<h2>Responses</h2>
<table><tr><th>response</th><th>unit</th><th>nominal</th><th>mean</th><th>std</th><th>p5</th><th>p50</th>
<th>p95</th><th>min</th><th>max</th><th>n</th><th>R² (linear)</th></tr>{''.join(rows)}</table>
<h2>Sensitivities</h2>
<p>Standardised regression coefficients (largest first)</p>
<table><tr><th>response</th><th>factors</th></tr>{''.join(sens)}</table>
<img src="{files.get('tornado', '')}" style="max-width:100%">
<h2>Scatter matrix</h2>
<img src="{files.get('scatter_matrix', '')}" style="max-width:100%">
{'<h2>Variants that did not converge</h2><ul>' + fails + '</ul>' if fails else ''}
</body></html>
"""


__all__ = ["analyse", "write_outputs", "src", "sobol_indices", "response_stats"]
