"""The first run after set-up: a fresh numba cache, the set-up step, then the first and a warm run.

A fresh checkout (or a new ``colcon build``) has no compiled solver kernel; ``make venv`` and
setup.py's install step compile it (``python -m virtual_kc.apps.kernel_cache``, what this
measures as ``setup_s``) so that the first ``virtual-kc run`` / ``rig`` only loads it. Here the
cache is a fresh NUMBA_CACHE_DIR (numba's own switch: the same cache files the checkout's
``__pycache__`` would hold), so the measurement never touches the developer's cache. Each run is
timed as in :mod:`benchmarks.e2e` (one fresh process, wall time around it). Target: the first run
takes at most 2 s longer than the warm run after it.
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

from . import e2e

TARGET_EXTRA_S = 2.0


def _one(name, make_cmd, env, tmp) -> dict:
    cmd, why = make_cmd(tmp / f"{name}_probe")
    if cmd is None:
        return {"available": False, "reason": why}
    out = {"available": True}
    for which in ("first", "warm"):
        cmd, _ = make_cmd(tmp / f"{name}_{which}")
        r = e2e._run_measured(cmd, env=env)
        out[f"{which}_wall_s"] = r.get("wall_s") if r.get("rc") == 0 else None
        out[f"{which}_cpu_s"] = (r.get("user_s", 0.0) + r.get("sys_s", 0.0)) if r.get("rc") == 0 else None
        if r.get("rc") != 0:
            tail = (r.get("stderr_tail") or r.get("error") or "").strip().splitlines()
            return {"available": True, "succeeded": False,
                    "reason": f"the {which} run failed (exit {r.get('rc')}): " + (tail[-1] if tail else "")}
    out["succeeded"] = True
    out["extra_s"] = out["first_wall_s"] - out["warm_wall_s"]
    out["met"] = out["extra_s"] <= TARGET_EXTRA_S
    return out


def first_run(plan) -> dict:
    if not plan.e2e:
        return {"skipped": True, "reason": "skipped in --smoke mode (the full run measures it)"}
    tmp = Path(tempfile.mkdtemp(prefix="vkc_bench_first_run_"))
    try:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba_cache"))
        setup = e2e._run_measured([sys.executable, "-m", "virtual_kc.apps.kernel_cache"], env=env)
        out = {"target": f"first run <= warm run + {TARGET_EXTRA_S:g} s",
               "setup_s": setup.get("wall_s") if setup.get("rc") == 0 else None,
               "setup_cpu_s": setup.get("user_s", 0.0) + setup.get("sys_s", 0.0),
               "setup_output": (setup.get("stdout_tail") or setup.get("error") or "").strip()[-300:]}
        out["offline"] = _one("offline", e2e.offline_command, env, tmp)
        out["rig"] = _one("rig", e2e.rig_command, env, tmp)
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _line(label, r) -> str:
    if not r.get("available") or not r.get("succeeded"):
        return f"  {label}: {r.get('reason', 'not measured')}"
    return (f"  {label}: first {r['first_wall_s']:.2f} s, warm {r['warm_wall_s']:.2f} s wall (CPU "
            f"{r['first_cpu_s']:.2f} / {r['warm_cpu_s']:.2f} s): {r['extra_s']:+.2f} s")


def text_lines(fr) -> list:
    if fr.get("skipped"):
        return [f"First run after set-up: {fr['reason']}"]
    L = [f"First run after set-up (fresh numba cache; set-up step {e2e_f(fr.get('setup_s'))} s, "
         f"target {fr['target']}):"]
    L.append(_line("virtual-kc run --sequence lateral.yaml", fr.get("offline", {})))
    L.append(_line("rig --sequence lateral.yaml", fr.get("rig", {})))
    return L


def markdown_rows(fr) -> list:
    if fr.get("skipped"):
        return []
    rows = []
    for k, label in (("offline", "`virtual-kc run`"), ("rig", "`rig`")):
        r = fr.get(k, {})
        if r.get("succeeded"):
            rows.append(f"| first {label} after set-up (fresh numba cache, set-up step "
                        f"{e2e_f(fr.get('setup_s'))} s) | {r['first_wall_s']:.2f} s vs {r['warm_wall_s']:.2f} s warm "
                        f"({r['extra_s']:+.2f} s) | - | - |")
    return rows


def targets(fr, add) -> None:
    for k, label in (("offline", "virtual-kc run"), ("rig", "rig")):
        r = (fr or {}).get(k, {})
        name = f"first {label} after set-up, over a warm run"
        goal = f"<= {TARGET_EXTRA_S:g} s"
        if r.get("succeeded"):
            add(name, goal, r["extra_s"], r["met"], unit="s",
                note=f"first {r['first_wall_s']:.2f} s, warm {r['warm_wall_s']:.2f} s; set-up step "
                     f"{e2e_f(fr.get('setup_s'))} s")
        else:
            add(name, goal, None, None, unit="s", note=(fr or {}).get("reason") or r.get("reason", "not measured"))


def e2e_f(v) -> str:
    return "-" if v is None else f"{v:.1f}"
