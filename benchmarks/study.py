"""Design-study benchmark (issue 15): ``python -m benchmarks --only study`` or
``python -m benchmarks.study [--variants N] [--smoke]``.

Measures, on ``studies/hardpoint_tolerance.yaml`` (Monte Carlo, 36 hardpoint factors, 7 solves a
variant):

- the cost of building one variant (``VariantBuilder.build``: a hardpoint perturbation of the
  frozen model, no YAML), target <= 1 ms;
- the throughput of ``--serial``, of a local cluster of 1 worker and of 2 workers (variants/s over
  the compute phase, from the first chunk submitted to the last written; the cluster's start-up,
  the workers' warm-up included, and its stop reported apart), target 2 workers >= 1.8x serial;
  8,000 variants in the engine's default chunks for that size (250: 32 chunks), the same
  boundaries for every backend; serial and 2 workers run in five pairs, in ABBA order (serial
  first in one pair, 2 workers first in the next: a steady drift of the host's speed then tilts
  alternate pairs both ways) and the median of the pairs' ratios is the figure; beside it, the
  machine's own ceiling: two independent serial processes at once against one alone;
- the scheduler overhead per chunk: the round trip of an empty task on the running cluster, and
  the part of the compute phase not spent inside chunks;
- the full study (default 100,000 variants, the target: <= 5 min with 2 local workers) and a
  projection to 10^6 variants on 64 workers, with its assumptions.

The variant count of the full run is ``--variants`` (default 100,000); on a shared machine, run
a smaller count and read the extrapolation (the report says which was measured).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


PAIRS = 5  # serial / 2-worker pairs of the comparison (the full run), in ABBA order


def _study(n: int, chunk: int | None = None):
    """The bundled hardpoint_tolerance study with ``n`` samples (everything else as bundled)."""
    from virtual_kc.study.spec import load_study, study_from_text
    base = load_study("hardpoint_tolerance")
    text = base.source.text.replace("  samples: 10000\n", f"  samples: {n}\n")
    if chunk:
        text = text.replace("chunk_size: 500 ", f"chunk_size: {chunk} ")
    assert f"samples: {n}" in text
    return study_from_text(text, base.file)


def _throughput(out, n):
    eng = out.summary["engine"]
    per_worker = {}
    for c, w, e, cpu in eng["chunk_times"]:
        per_worker.setdefault(w, []).append((e, cpu))
    # steady state: each worker's chunks after its first (the first pays the imports)
    steady = [e for es in per_worker.values() for e, _ in es[1:]]
    steady_cpu = [cpu for es in per_worker.values() for _, cpu in es[1:]]
    chunk = eng["chunk_size"]
    return {"variants": n, "compute_s": eng["compute_s"], "variants_per_s": n / eng["compute_s"],
            "cluster_start_s": eng.get("cluster_start_s"), "warm_up_s": eng.get("warm_up_s"),
            "cluster_stop_s": eng.get("cluster_stop_s"), "workers": eng.get("workers", 1),
            "chunks": eng["chunks"], "chunk_size": chunk,
            "in_chunks_s": sum(e for _, _, e, _ in eng["chunk_times"]),
            "in_chunks_cpu_s": sum(c for _, _, _, c in eng["chunk_times"]),
            "steady_ms_per_variant": (1e3 * statistics.median(steady) / chunk) if steady else None,
            "steady_cpu_ms_per_variant": (1e3 * statistics.median(steady_cpu) / chunk) if steady_cpu else None,
            "converged": out.summary["variants"]["converged"], "wall_s": out.wall_s,
            "client_write_ms_per_chunk": (1e3 * eng["client_write_s"] / eng["chunks"]) if eng.get("client_write_s")
            else None}


_SERIAL_PROCESS = """\
import json, sys, tempfile
sys.path.insert(0, {repo!r})
from benchmarks.study import _study
from virtual_kc.study.engine import run_study
out = run_study(_study({n}, {chunk}), out_dir=tempfile.mkdtemp() + "/s", backend="serial", progress=False,
                report=False)
print(json.dumps({{"compute_s": out.summary["engine"]["compute_s"]}}))
"""


def _machine_ceiling(n: int, chunk: int) -> dict:
    """What two cores give two independent processes here: one ``--serial`` study process alone,
    then two at once (no Dask, nothing shared), ``2 x alone / together`` from their compute
    phases. On this virtual machine two busy CPUs each run slower than one alone (the host's
    cores, caches or siblings are shared), so this, not 2.0, is the most 2 workers can give."""
    import subprocess
    repo = str(Path(__file__).resolve().parent.parent)
    code = _SERIAL_PROCESS.format(repo=repo, n=n, chunk=chunk)

    def start():
        return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)

    def compute_s(p):
        out, _ = p.communicate(timeout=600)
        return json.loads(out.strip().splitlines()[-1])["compute_s"]

    alone = compute_s(start())
    a, b = start(), start()
    together = max(compute_s(a), compute_s(b))
    return {"variants": n, "alone_s": alone, "together_s": together, "ceiling": 2 * alone / together}


def _empty_task_overhead_ms(workers: int, n_tasks: int) -> dict:
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      host="127.0.0.1") as cl, Client(cl) as c:
        c.wait_for_workers(workers)
        c.gather(c.map(int, range(2 * workers), pure=False))  # warm
        t = time.perf_counter()
        c.gather(c.map(int, range(n_tasks), pure=False))
        dt = time.perf_counter() - t
    return {"tasks": n_tasks, "workers": workers, "ms_per_task": 1e3 * dt / n_tasks}


def study(plan_or_smoke, variants: int | None = None) -> dict:
    smoke = getattr(plan_or_smoke, "smoke", plan_or_smoke)
    from virtual_kc.study.engine import default_chunk_size, run_study
    from virtual_kc.study.evaluate import VariantBuilder
    from virtual_kc.study.spec import design_matrix
    n_full = variants or (400 if smoke else 100_000)
    n_cmp = 200 if smoke else min(n_full, 8000)  # serial vs 1 vs 2 workers
    res = {"study": "hardpoint_tolerance", "smoke": bool(smoke), "cores": os.cpu_count(),
           "load_average_start": list(os.getloadavg())}
    st = _study(2000)
    X = design_matrix(st)
    vb = VariantBuilder(st)
    vb.build(X[0])
    t = time.perf_counter()
    c = time.process_time()
    for row in X[:2000]:
        vb.build(row)
    res["build_variant_ms"] = 1e3 * (time.perf_counter() - t) / 2000
    res["build_variant_cpu_ms"] = 1e3 * (time.process_time() - c) / 2000
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        # the engine's own chunking for this many variants (n/32, within 50..1000), what a study
        # without chunk_size gets: with the bundled 500 (8 chunks of 4,000), each worker ran 4
        # and one waited for the other's last for half a chunk on average, ~12 % of the phase,
        # a property of the small comparison, not of the engine (the 100k study has 200). With
        # 4,000 variants (chunks of 125) the client's and scheduler's share of a core per chunk
        # (~10 ms: the result, its Parquet file, the transitions) was ~4 % of the phase; 8,000
        # (chunks of 250) halves that, as a study of that size gets it
        cmp_chunk = default_chunk_size(n_cmp)
        s = _study(n_cmp, cmp_chunk)
        # serial and 2 workers in PAIRS pairs, the ratio of each pair taken: the host's speed
        # drifts by up to 2x over minutes (benchmarks.machine.speed_probe), so one serial run
        # against one 2-worker run a minute later measures the host as much as the engine; ABBA
        # order (serial first in even pairs, 2 workers first in odd ones); the pair with the
        # median ratio is reported as "serial" and "local_2"
        from .machine import speed_probe
        pairs = []
        for k in range(1 if smoke else PAIRS):
            probe = speed_probe()
            runs = {}
            for backend in (("serial", "local") if k % 2 == 0 else ("local", "serial")):
                runs[backend] = _throughput(run_study(s, backend=backend, workers=2 if backend == "local" else None,
                                                      out_dir=d / f"pair{k}_{backend}", progress=False, report=False,
                                                      log=lambda m: None), n_cmp)
            ser, two = runs["serial"], runs["local"]
            pairs.append({"serial": ser, "local_2": two, "ratio": two["variants_per_s"] / ser["variants_per_s"],
                          "first": "serial" if k % 2 == 0 else "local_2",
                          "probe_ms_before": probe, "probe_ms_after": speed_probe()})
        mid = sorted(pairs, key=lambda p: p["ratio"])[len(pairs) // 2]
        res["serial"], res["local_2"] = mid["serial"], mid["local_2"]
        res["pairs"] = [{"serial_variants_per_s": p["serial"]["variants_per_s"],
                         "local_2_variants_per_s": p["local_2"]["variants_per_s"], "ratio": p["ratio"],
                         "first": p["first"],
                         "probe_ms_before": p["probe_ms_before"], "probe_ms_after": p["probe_ms_after"]}
                        for p in pairs]
        res["machine_ceiling"] = _machine_ceiling(n_cmp, cmp_chunk)
        if not smoke:
            res["local_1"] = _throughput(run_study(s, backend="local", workers=1, out_dir=d / "local1",
                                                   progress=False, report=False, log=lambda m: None), n_cmp)
        res["overhead"] = _empty_task_overhead_ms(2, 50 if smoke else 500)
        full = _study(n_full)
        out = run_study(full, backend="local", workers=2, out_dir=d / "full", progress=False, report=True,
                        log=lambda m: None)
        res["full"] = _throughput(out, n_full)
        eng = out.summary["engine"]
        in_chunks = res["full"]["in_chunks_s"] / res["full"]["workers"]
        res["full"]["not_in_chunks_per_chunk_ms"] = 1e3 * max(0.0, eng["compute_s"] - in_chunks) / eng["chunks"]
    res["speedup_2_workers"] = mid["ratio"]  # the median of the pairs' ratios
    if "local_1" in res:
        res["speedup_1_worker"] = res["local_1"]["variants_per_s"] / res["serial"]["variants_per_s"]
        # the engine's own scaling, without the serial process (whose heap, the bench's, is larger
        # than a fresh worker's: 1 worker ran 1.14x serial in the run that added this)
        res["speedup_2_vs_1_workers"] = res["local_2"]["variants_per_s"] / res["local_1"]["variants_per_s"]
    f = res["full"]
    res["full_extrapolated_to_100k_s"] = ((f["cluster_start_s"] or 0) + 100_000 / f["variants_per_s"]
                                          + (f["cluster_stop_s"] or 0))
    # what the same work takes on two cores of its own: the workers' CPU time per variant (on a
    # shared machine, wall time per variant is inflated by the other processes' share of the cores)
    cpu_ms = f["steady_cpu_ms_per_variant"] or 1e3 * f["in_chunks_cpu_s"] / n_full
    res["full_100k_unshared_estimate_s"] = ((f["cluster_start_s"] or 0) + 100_000 * cpu_ms / 1e3 / f["workers"]
                                            + (f["cluster_stop_s"] or 0))
    ser_cpu = 1e3 * res["serial"]["in_chunks_cpu_s"] / res["serial"]["variants"]
    two_cpu = 1e3 * res["local_2"]["in_chunks_cpu_s"] / res["local_2"]["variants"]
    res["speedup_2_workers_cpu"] = 2 * ser_cpu / two_cpu  # if each worker had a core: 2 x (serial / worker cost)
    # projection: 10^6 variants on 64 workers
    ms_v = cpu_ms
    sched_ms = res["overhead"]["ms_per_task"]
    n_chunks = 1_000_000 // 1000
    compute = 1e6 * ms_v / 1e3 / 64
    # the client receives and writes every chunk: it keeps up when that takes less than the
    # interval between two chunk results (a 1000-variant chunk every 1000 * ms_v / 64 ms)
    write_ms = 2 * (f["client_write_ms_per_chunk"] or 0.0)  # chunks of 1000 instead of 500
    res["client_keeps_up_1e6_on_64"] = {"write_ms_per_1000_chunk": write_ms,
                                        "interval_between_chunks_ms": 1000 * ms_v / 64}
    res["projection_1e6_on_64"] = {
        "seconds": compute + n_chunks * sched_ms / 1e3 + 15.0,
        "assumptions": (f"{ms_v:.3g} ms CPU per variant per worker (this machine's steady state, "
                        f"{f['workers']} workers); 64 workers of the same speed, one per core, no contention; chunks of 1000 "
                        f"(1000 tasks); the scheduler's cost {sched_ms:.3g} ms per task paid serially; 15 s to "
                        "start the workers and load virtual_kc; results gathered and written by the client as "
                        f"they come, overlapping the compute ({write_ms:.0f} ms a chunk against a chunk every "
                        f"{1000 * ms_v / 64:.0f} ms)"),
    }
    res["load_average_end"] = list(os.getloadavg())
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.study", description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=None, help="size of the full study (default 100,000)")
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--out", help="write the JSON results here")
    a = ap.parse_args(argv)
    r = study(a.smoke, a.variants)
    text = json.dumps(r, indent=1)
    if a.out:
        Path(a.out).write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
