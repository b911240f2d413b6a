"""What the figures were measured on: CPU, cores, memory, Python, numpy/scipy and their BLAS."""
from __future__ import annotations

import datetime as _dt
import os
import platform
import sys


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _mem_total_gb():
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    return round(int(line.split()[1]) / 1024 ** 2, 1)
    except (OSError, ValueError, IndexError):
        pass
    return None


def _blas() -> dict:
    """BLAS/LAPACK in use: threadpoolctl's view if it is installed (not a dependency), else the
    build configuration numpy reports."""
    out = {}
    try:
        import threadpoolctl  # noqa: F401 -- optional, never added as a dependency
        import numpy  # noqa: F401  (loads the BLAS so threadpoolctl sees it)
        import scipy.linalg  # noqa: F401
        out["source"] = "threadpoolctl"
        out["libraries"] = [{k: v for k, v in d.items() if k in ("internal_api", "version", "num_threads",
                                                                  "threading_layer", "architecture", "prefix")}
                            for d in threadpoolctl.threadpool_info()]
        return out
    except ImportError:
        pass
    try:
        import numpy as np
        cfg = np.show_config(mode="dicts")
        deps = cfg.get("Build Dependencies", {})
        out["source"] = "numpy.show_config (threadpoolctl not installed)"
        for k in ("blas", "lapack"):
            d = deps.get(k, {})
            out[k] = {"name": d.get("name"), "version": d.get("version"),
                      "configuration": d.get("openblas configuration")}
    except Exception as e:  # pragma: no cover - depends on the numpy build
        out["error"] = repr(e)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        if var in os.environ:
            out[var] = os.environ[var]
    return out


def machine_info() -> dict:
    import numpy as np
    info = {
        "date": _dt.datetime.now(_dt.timezone.utc).astimezone().isoformat(timespec="seconds"),
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "cores_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "memory_gb": _mem_total_gb(),
        "load_average_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "numpy": np.__version__,
    }
    try:
        import scipy
        info["scipy"] = scipy.__version__
    except ImportError:
        info["scipy"] = None
    info["blas"] = _blas()
    return info


def solver_info() -> dict:
    """What the fast solver offers right now (it is being optimised while this harness exists)."""
    import importlib
    import virtual_kc
    from .cases import _batch_api
    sb = _batch_api()
    info = {"virtual_kc": getattr(virtual_kc, "__version__", "?"),
            "solve_batch": f"{sb.__module__}.solve_batch" if sb else None}
    try:
        import subprocess
        from pathlib import Path
        repo = Path(__file__).resolve().parent.parent
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=repo, capture_output=True,
                             text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "virtual_kc/solver", "virtual_kc/model"],
                               cwd=repo, capture_output=True, text=True, timeout=5).stdout.strip()
        info["git_commit"] = rev or None
        info["solver_tree_modified"] = bool(dirty)
    except Exception:
        info["git_commit"] = None
    try:
        k = importlib.import_module("virtual_kc.solver.kernel")
        info["kernel_module"] = True
        for attr in ("BACKEND", "backend", "KERNEL", "AVAILABLE", "available"):
            if hasattr(k, attr):
                v = getattr(k, attr)
                info[f"kernel.{attr}"] = v() if callable(v) else (v if isinstance(v, (str, bool, int, float)) else repr(v))
    except Exception as e:
        info["kernel_module"] = False if isinstance(e, ModuleNotFoundError) else f"import failed: {e!r}"
    return info


#: The host-speed probe's fixed work: a pure-Python loop (the interpreter-bound part of a step)
#: and a small dense solve (the numeric part), about 40 ms on this machine when it is quiet.
PROBE_LOOP = 400_000
PROBE_SOLVES = 300
#: The probe's spread (slowest / fastest of a run) beyond which the run's timings are flagged.
PROBE_SPREAD_LIMIT = 1.25


def speed_probe(repeats: int = 5) -> float:
    """Milliseconds for the probe's fixed work, the fastest of ``repeats``: the host's speed now.

    On a virtual machine whose host runs other guests, the same work takes up to twice as long
    from one minute to the next (measured on this machine: 0.25 to 0.47 s for one loop), which
    neither the load average nor the process's CPU time shows. The bench runs the probe before
    each section, so a figure can be read against the speed it was measured at."""
    import time

    import numpy as np
    rng = np.random.default_rng(0)
    A = rng.standard_normal((90, 90)) + 90 * np.eye(90)  # the size of an axle's tangent
    b = rng.standard_normal(90)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        s = 0
        for i in range(PROBE_LOOP):
            s += i * i
        for _ in range(PROBE_SOLVES):
            np.linalg.solve(A, b)
        best = min(best, time.perf_counter() - t)
    return 1e3 * best


def probe_summary(probes: dict) -> dict:
    """``{section: probe ms}`` -> the spread over the run and whether it is beyond the limit."""
    vals = [v for v in probes.values() if v]
    if not vals:
        return {"probes_ms": probes}
    spread = max(vals) / min(vals)
    return {"probes_ms": probes, "fastest_ms": min(vals), "slowest_ms": max(vals), "spread": spread,
            "spread_limit": PROBE_SPREAD_LIMIT, "steady": spread <= PROBE_SPREAD_LIMIT}
