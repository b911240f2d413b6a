"""Fit benchmark (issue 28): ``python -m benchmarks --only fit`` or ``python -m benchmarks.fit [--smoke]``.

On the bundled example (examples/correlation: the paper's double wishbone, five measured loops of
a car that differs in nine parameters, 201 samples), measures the wall time of ``run_fit``:

- **9 parameters** (examples/correlation/fit.yaml), ``--serial`` and a local Dask cluster of 2
  workers (its start-up included), target <= 60 s on this 2-core machine;
- **20 parameters**: the nine and eleven more (chassis-side z and rotational rates, wheel-side
  rotational rates, four more hardpoint heights), serial, target <= 300 s;

each with its evaluations, iterations, the recovered values against the truth and whether every
truth lies inside its 95 % interval. The smoke run fits three parameters on two thinned tests.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EX = REPO / "examples" / "correlation"
MORE = """
  - {bushing_rate: chassis, directions: [z], scale: [0.5, 2.0], name: chassis_z}
  - {bushing_rate: chassis, directions: [rx], scale: [0.5, 2.0], name: chassis_rx}
  - {bushing_rate: chassis, directions: [ry], scale: [0.5, 2.0], name: chassis_ry}
  - {bushing_rate: chassis, directions: [rz], scale: [0.5, 2.0], name: chassis_rz}
  - {bushing_rate: wheel, directions: [rx], scale: [0.5, 2.0], name: wheel_rx}
  - {bushing_rate: wheel, directions: [ry], scale: [0.5, 2.0], name: wheel_ry}
  - {bushing_rate: wheel, directions: [rz], scale: [0.5, 2.0], name: wheel_rz}
  - {hardpoint: UAW, axis: z, range_mm: [-5, 5]}
  - {hardpoint: LAFc, axis: z, range_mm: [-5, 5]}
  - {hardpoint: LARc, axis: z, range_mm: [-5, 5]}
  - {hardpoint: Sw, axis: z, range_mm: [-5, 5]}
"""


def _truth():
    sys.path.insert(0, str(EX))
    try:
        import make_measured
    finally:
        sys.path.remove(str(EX))
    return make_measured.TRUTH


def _one(text: str, backend: str, workers=None, truth=None) -> dict:
    import tempfile

    from virtual_kc.study.fit import run_fit
    from virtual_kc.study.fit_spec import fit_from_text
    problem = fit_from_text(text, str(EX / "fit.yaml"))
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        out = run_fit(problem, out_dir=Path(d) / "fit", backend=backend, workers=workers, progress=lambda s: None,
                      compare_report=False)
        wall = time.perf_counter() - t0
    r = out.result
    truth = truth or {}
    params = []
    for p in r["parameters"]:
        t = truth.get(p["name"], p["nominal"])
        params.append({"name": p["name"], "truth": t, "value": p["value"], "ci_low": p["ci_low"],
                       "ci_high": p["ci_high"], "identifiable": p["identifiable"],
                       "inside": None if p["ci_low"] is None else bool(p["ci_low"] <= t <= p["ci_high"])})
    return {"parameters_n": len(problem.factors), "samples": sum(t.measured.n_samples for t in problem.tests),
            "backend": r["backend"], "workers": r["workers"], "wall_s": wall, "fit_s": r["wall_s"],
            "evaluations": r["evaluations"], "iterations": max((s["nfev"] for s in r["starts"]), default=0),
            "cost_nominal": r["cost_nominal"], "cost": r["cost"], "parameters": params,
            "all_inside": all(p["inside"] is not False for p in params)}


def fit_bench(plan_or_smoke) -> dict:
    smoke = plan_or_smoke is True or getattr(plan_or_smoke, "smoke", False) or (
        getattr(plan_or_smoke, "name", "") == "smoke")
    text9 = (EX / "fit.yaml").read_text()
    truth = _truth()
    if smoke:
        head, params = text9.split("parameters:", 1)
        lines = [ln for ln in params.splitlines() if ln.strip().startswith("- {")]
        keep = [ln for ln in lines if "chassis_y" in ln or "wheel_xyz" in ln or "trackrod_rate" in ln]
        small = ("name: smoke\nmodel: double_wishbone\ntests:\n  - {file: measured/lateral.csv, samples: [1, 12]}\n"
                 "  - {file: measured/aligning_torque.csv, samples: [1, 12]}\nparameters:\n" + "\n".join(keep) + "\n")
        return {"smoke": True, "three_serial": _one(small, "serial", truth=truth)}
    out = {"smoke": False, "targets": {"nine_s": 60.0, "twenty_s": 300.0}}
    out["nine_serial"] = _one(text9, "serial", truth=truth)
    out["nine_2_workers"] = _one(text9, "local", workers=2, truth=truth)
    out["twenty_serial"] = _one(text9.rstrip("\n") + MORE, "serial", truth=truth)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true")
    a = ap.parse_args(argv)
    print(json.dumps(fit_bench(a.smoke), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
