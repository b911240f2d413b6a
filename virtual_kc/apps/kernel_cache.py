"""numba's on-disk cache of the solver kernel (:mod:`.kernel`): is it warm, and warming it.

The compiled kernel takes ~30 s to compile, once; numba then keeps its machine code on disk
(``cache=True``) and a later process loads it in ~0.3 s. How numba 0.68 keys a cache entry, which
decides whether an install finds the code compiled at build time:

- **where**: ``__pycache__`` next to ``kernel.py`` when that folder is writable (the checkout of
  ``make venv``, a colcon install); else ``$NUMBA_CACHE_DIR/<folder>_<sha1 of the folder's
  absolute path>`` when NUMBA_CACHE_DIR is set; else numba's user-wide cache (``~/.cache/numba``).
  A read-only ``__pycache__`` is not read: numba needs to be able to write where it reads.
- **index** (``kernel.<function>-<line>.py311.nbi``): valid for one numba version and one content
  of ``kernel.py`` (of ``details_kernel.py`` and ``response_kernel.py`` for the post-processing kernels) (a SHA-256 of the file, not its mtime: a copy of the file hits);
- **entry**: the argument types, the CPU (LLVM target triple, CPU name and features) and a hash of
  the function's bytecode (so one Python minor version).

``make venv`` and ``colcon build`` (setup.py) run ``python -m virtual_kc.apps.kernel_cache``
after installing, which compiles into the cache the installed package will use. Whatever is still
to compile at run time is said on the progress line (:func:`compile_note`).
"""
from __future__ import annotations

import argparse
import sys
import time

from ..sinks import cdr_kernel
from ..solver import details_kernel, kernel, response_kernel

#: The kernels Python calls (the others are compiled into them): the solver's (:mod:`.kernel`) and
#: the post-processing's (:mod:`.details_kernel`, what ``SolveResult.details`` computes;
#: :mod:`.response_kernel`, the compliance and bump response of ``SolveResult.wheel_responses``) and
#: the recorder's (:mod:`virtual_kc.sinks.cdr_kernel`, the CSV row's KeyValues of every step).
ENTRY_POINTS = ("newton_kernel", "jacobian_kernel", "residual_kernel", "stats_kernel", "details_kernel",
                "applied_load_kernel", "wheel_responses_kernel", "key_values_kernel")
#: The modules whose kernels are cached (each keyed by its own file's content).
MODULES = (kernel, details_kernel, response_kernel, cdr_kernel)
#: What a first run prints while the kernel compiles (run progress line, rig log).
COMPILE_NOTE = "compiling the solver kernel, once (about 30 s; later runs load it from numba's cache)"


def _dispatchers(names=None):
    if not kernel.AVAILABLE:
        return {}
    from numba.core.registry import CPUDispatcher

    found = {n: d for mod in MODULES for n, d in vars(mod).items()
             if isinstance(d, CPUDispatcher) and d.py_func.__module__ == mod.__name__}
    return {n: found[n] for n in (names or found)}


def _on_disk(d) -> bool:
    """True when numba's cache holds machine code of ``d`` that this process can load: the index
    is of this numba and this kernel.py, and one of its entries is for this CPU and bytecode
    (the check numba itself makes, without loading the code)."""
    cache = d._cache
    index_file = getattr(cache, "_cache_file", None)
    if index_file is None:  # NullCache: no locator could be used (nothing writable)
        return False
    index = index_file._load_index()
    codegen = d.targetctx.codegen()
    return any(cache._index_key(key[0], codegen) == key for key in index)


def state() -> str:
    """``"loaded"`` (this process has the kernel), ``"cached"`` (on disk, loads in well under
    a second), ``"compile"`` (the first solve compiles it), ``"numpy"`` (no numba: the numpy
    residual is used) or ``"unknown"`` (numba's cache internals changed)."""
    ds = _dispatchers(ENTRY_POINTS)
    if not ds:
        return "numpy"
    try:
        if all(d.overloads for d in ds.values()):
            return "loaded"
        return "cached" if all(d.overloads or _on_disk(d) for d in ds.values()) else "compile"
    except Exception:  # noqa: BLE001 - private numba API: say nothing rather than fail a run
        return "unknown"


def compile_note() -> str | None:
    """The progress-line text when the next solve must compile the kernel, else None."""
    return COMPILE_NOTE if state() == "compile" else None


def cache_dir() -> str | None:
    """Where numba reads and writes the kernel's cache (None without numba or a usable place)."""
    d = _dispatchers(["newton_kernel"]).get("newton_kernel")
    return getattr(d.stats, "cache_path", None) if d is not None else None


def compile_stats() -> dict:
    """{kernel: {"signatures", "cache_hits", "cache_misses"}} of this process so far: a miss is
    a compilation, a hit machine code loaded from the cache."""
    out = {}
    for name, d in _dispatchers().items():
        st = d.stats
        out[name] = {"signatures": len(d.signatures), "cache_hits": sum(st.cache_hits.values()),
                     "cache_misses": sum(st.cache_misses.values())}
    return out


def warm_up(model="double_wishbone.yaml") -> dict:
    """Compile (or load) every kernel signature a run uses: the bundled lateral sequence's
    steps (Newton, compliance and geometry metrics: ``SolveResult.wheel_responses``) and the compiled residual, Jacobian and residual statistics
    that :func:`virtual_kc.solver.newton.solve` and the gradients call, and the compiled
    ``SolveResult.details`` (every step's channels). Returns
    :func:`compile_stats` and the time taken."""
    import numpy as np

    from ..kc.runner import iter_steps
    from ..kc.sequence_file import sequence_from_text
    from ..model.loading import load_model

    t0 = time.perf_counter()
    if kernel.AVAILABLE:
        m = load_model(model)
        seq = sequence_from_text(
            "name: kernel_warm_up\nbase: {Fz_N: 4709}\nphases:\n  - name: lateral\n    load_at: contact_patch\n"
            "    sweep: {Fy_N: {from: 0, to: 2000, steps: 3}}\n", "<kernel warm-up>")
        for _ in iter_steps(m, seq):
            pass
        from ..solver.loads import LoadCase
        from ..solver.newton import solve

        result = solve(m, LoadCase.at_wheel(m, (0.0, 0.0, 4709.0)))
        res, jac = kernel.bind(m, result.action)
        f = res(result.x)
        jac(result.x)
        kernel.residual(m, result.x, result.action)
        kernel.jacobian(m, result.x, result.action)
        mmask = np.zeros(f.shape[0], dtype=bool)
        kernel.stats_kernel(f, mmask, 1.0, 1.0)
        details_kernel.applied_load(details_kernel.details(m, result.x, result.action), result.action)
        from ..sinks import cdr
        cdr.encode_part("status", ((0, 0), [(0, "warm-up", "", "", [(f"k{i}", str(i)) for i in range(40)])]))
    return {"seconds": time.perf_counter() - t0, "kernels": compile_stats()}


def main(argv=None) -> int:
    """``python -m virtual_kc.apps.kernel_cache [--check]``: fill numba's cache (a few tenths
    of a second when it is warm already); ``--check``: exit 1 if the next run would compile."""
    ap = argparse.ArgumentParser(prog="python -m virtual_kc.apps.kernel_cache", description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only say whether the cache is warm (exit 1 if not)")
    ap.add_argument("--model", default="double_wishbone.yaml",
                    help="model file the warm-up solves (default: the bundled double_wishbone.yaml)")
    a = ap.parse_args(argv)
    before = state()
    where = cache_dir()
    if a.check or before in ("numpy", "unknown"):
        print(f"virtual_kc solver kernel: {before} (cache: {where})")
        return 1 if a.check and before == "compile" else 0
    if before == "compile":
        print(f"virtual_kc: {COMPILE_NOTE.split(' (')[0]} into {where} ...", flush=True)
    out = warm_up(a.model)
    misses = sum(k["cache_misses"] for k in out["kernels"].values())
    after = state()
    verb = f"compiled in {out['seconds']:.1f} s" if misses else f"already cached (loaded in {out['seconds']:.1f} s)"
    print(f"virtual_kc: solver kernel {verb}; cache {where}: {after}")
    return 0 if after in ("loaded", "cached") else 1


if __name__ == "__main__":
    sys.exit(main())
