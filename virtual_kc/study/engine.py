"""Run a study: chunks of variants on a backend, one Parquet file per chunk, then the analysis.

Backends (the same chunks, the same bits):

- ``serial``: no Dask; the chunks one after the other in this process (debugging, reference);
- ``local`` (default): a Dask ``LocalCluster`` of ``workers`` worker processes (default: the
  usable cores), one thread each, started and stopped here. Call it from code guarded by
  ``if __name__ == "__main__"`` (the CLI is): worker processes are spawned;
- ``scheduler``: an existing Dask cluster (``tcp://host:8786``).

Chunks are the variants ``[c * chunk_size, (c + 1) * chunk_size)``; the chunk size is a function
of the study only (its ``chunk_size``, or :func:`default_chunk_size` of the number of variants),
never of the backend or of the number of workers. Each finished chunk is written at once as
``variants/chunk-NNNNNN.parquet`` (atomically: a temporary file renamed), so a study that is
interrupted keeps every finished chunk and ``resume`` skips them. When a worker dies, Dask runs
its chunk again elsewhere; a chunk is written when its result arrives, once.

Dask and pyarrow are imported here, lazily, never when ``virtual_kc`` is imported.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import VirtualKCError
from ..apps.run import Progress as _RunProgress
from ..signals import hold_signals
from .evaluate import evaluate_chunk, warm_up
from .spec import Study, design_matrix, load_study, nominal_row

CHUNK_DIR = "variants"
MANIFEST = "study.json"
MIN_CHUNK, MAX_CHUNK, TARGET_CHUNKS = 50, 1000, 32


class StudyOutputError(VirtualKCError):
    """The output folder cannot be used (exists without --resume, or holds another study)."""


@dataclass
class StudyOutcome:
    out_dir: Path
    n_variants: int
    n_converged: int
    n_chunks: int
    chunks_run: int
    chunks_skipped: int
    backend: str
    summary: dict
    wall_s: float
    notes: list = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        return 0 if self.n_converged == self.n_variants else 1


def default_chunk_size(n: int) -> int:
    """Variants per task: about ``n / 32`` tasks' worth, within 50..1000 (a function of ``n`` only)."""
    return max(1, min(n, max(MIN_CHUNK, min(MAX_CHUNK, math.ceil(n / TARGET_CHUNKS)))))


def chunk_bounds(n: int, size: int) -> list:
    return [(a, min(n, a + size)) for a in range(0, n, size)]


def usable_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def chunk_path(out_dir: Path, c: int) -> Path:
    return Path(out_dir) / CHUNK_DIR / f"chunk-{c:06d}.parquet"


# ------------------------------------------------------------------------------------------------
def _schema(study: Study):
    import pyarrow as pa
    fields = [pa.field("variant", pa.int64()), pa.field("chunk", pa.int32())]
    fields += [pa.field(f.name, pa.float64()) for f in study.factors]
    fields += [pa.field(r.name, pa.float64()) for r in study.responses]
    fields += [pa.field("converged", pa.bool_()), pa.field("iterations", pa.int32()),
               pa.field("message", pa.string())]
    meta = {"virtual_kc.study": study.name,
            "virtual_kc.units": json.dumps({**{f.name: _factor_unit(f) for f in study.factors},
                                            **{r.name: r.unit for r in study.responses}})}
    return pa.schema(fields, metadata=meta)


def _factor_unit(f) -> str:
    return {"hardpoint": "mm (offset)", "rod_preload": "N (offset)"}.get(f.kind, "scale factor")


def write_chunk(out_dir: Path, c: int, cols: dict, schema) -> Path:
    """One chunk's rows as a Parquet file, written to a temporary name and renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pa.Table.from_pydict({f.name: cols[f.name] for f in schema}, schema=schema)
    p = chunk_path(out_dir, c)
    tmp = p.with_name(p.name + ".tmp")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, p)
    except BaseException:  # Ctrl-C, SIGTERM, a full disk: no half-written chunk stays behind
        tmp.unlink(missing_ok=True)
        raise
    return p


def read_dataset(out_dir) -> dict:
    """Every chunk of a run folder as numpy columns, sorted by variant index."""
    import pyarrow.parquet as pq
    files = sorted((Path(out_dir) / CHUNK_DIR).glob("chunk-*.parquet"))
    if not files:
        return {}
    import pyarrow as pa
    table = pa.concat_tables([pq.read_table(f) for f in files])
    order = np.argsort(np.asarray(table.column("variant")), kind="stable")
    return {n: np.asarray(table.column(n).to_numpy(zero_copy_only=False))[order] for n in table.column_names}


def _chunk_done(out_dir: Path, c: int, n_rows: int) -> bool:
    p = chunk_path(out_dir, c)
    if not p.is_file():
        return False
    try:
        import pyarrow.parquet as pq
        return pq.ParquetFile(p).metadata.num_rows == n_rows
    except Exception:  # noqa: BLE001 - a damaged file is run again
        return False


# ------------------------------------------------------------------------------------------------
class Progress(_RunProgress):
    """The run's progress bar (:class:`virtual_kc.apps.run.Progress`), counted in variants."""

    failed = 0

    def add(self, n: int, failed: int) -> None:
        self.n += n
        self.failed += failed
        if not self.enabled:
            return
        frac = min(1.0, self.n / self.total)
        dt = time.perf_counter() - self.t0
        rate = self.n / dt if dt > 0 else 0.0
        self.stream.write(f"\r[{'#' * int(30 * frac):<30}] {self.n}/{self.total} variants, {rate:.0f}/s"
                          + (f", {self.failed} not converged" if self.failed else "") + " " * 8)
        self.stream.flush()


def _prepare(out_dir: Path, study: Study, n: int, size: int, resume: bool) -> None:
    manifest = {"format": "virtual_kc.study/1", "study": study.name, "digest": study.source.digest,
                "n_variants": n, "chunk_size": size}
    mp = out_dir / MANIFEST
    if out_dir.exists() and any(out_dir.iterdir()):
        if not resume:
            raise StudyOutputError(f"the study folder {out_dir} exists; give another --out, or --resume to "
                                   "finish it")
        try:
            old = json.loads(mp.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise StudyOutputError(f"{out_dir} is not a study folder (no readable {MANIFEST}); "
                                   "give another --out") from None
        for k in ("digest", "n_variants", "chunk_size"):
            if old.get(k) != manifest[k]:
                raise StudyOutputError(f"{out_dir} holds another study ({k} differs: the study file changed "
                                       "since); give another --out")
    (out_dir / CHUNK_DIR).mkdir(parents=True, exist_ok=True)
    mp.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    trim = "".join(f"# run with --set {n}={v}\n" for n, v in study.source.overrides)  # as a run's sequence.yaml
    (out_dir / "study.yaml").write_text(trim + study.source.text, encoding="utf-8")


def default_out_dir(name: str, root="runs") -> Path:
    """``<root>/study-<name>-<YYYYmmdd-HHMMSS>`` (a new folder, as a run's)."""
    from ..apps.run import default_run_dir
    return default_run_dir(f"study-{name}", root)


def run_study(study, *, out_dir=None, backend: str = "local", workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, progress=None, report: bool = True,
              log=None, runs_root="runs", overrides=()) -> StudyOutcome:
    """Run a study (a :class:`Study` or a study file name/path) and write its folder.

    ``backend``: "local" (a LocalCluster of ``workers`` processes, default the usable cores),
    "scheduler" (an existing cluster at ``scheduler``) or "serial". ``resume``: finish the study
    in ``out_dir``, skipping the chunks already written. ``progress``: None = a bar on stderr when
    it is a terminal. ``log``: a callable for one-line notes (the dashboard address), default
    stderr. Raises ConfigError for a bad study and StudyOutputError for an unusable folder.
    """
    t0 = time.perf_counter()
    if not isinstance(study, Study):
        study = load_study(study, overrides=overrides)
    elif overrides:
        raise ValueError("overrides: give the study by file name (its sequences are parsed with them)")
    if backend not in ("local", "scheduler", "serial"):
        raise ValueError(f"backend must be local, scheduler or serial, got {backend!r}")
    log = log or (lambda s: print(s, file=sys.stderr))
    X = design_matrix(study)
    n = len(X)
    size = study.chunk_size or default_chunk_size(n)
    bounds = chunk_bounds(n, size)
    out_dir = Path(out_dir) if out_dir else default_out_dir(study.name, runs_root)
    _prepare(out_dir, study, n, size, resume)
    schema = _schema(study)
    todo = [c for c, (a, b) in enumerate(bounds) if not (resume and _chunk_done(out_dir, c, b - a))]
    skipped = len(bounds) - len(todo)
    bar = Progress(n, sys.stderr.isatty() if progress is None else bool(progress))
    bar.add(sum(b - a for c, (a, b) in enumerate(bounds) if c not in set(todo)), 0)
    notes = []
    timing = {"chunks": {}}
    src = study.source
    if backend == "serial" and todo:
        with hold_signals():  # as each worker does before the compute phase (the study, the kernels)
            timing["warm_up_s"] = warm_up(src)["seconds"]
    t_compute = time.perf_counter()
    try:
        if backend == "serial" or not todo:
            for c in todo:
                a, b = bounds[c]
                # Ctrl-C / SIGTERM between two chunks, never inside the compiled solver (a Python
                # exception raised in a numba call surfaces as a SystemError) nor half a chunk written
                with hold_signals():
                    cols = evaluate_chunk(src, c, a, X[a:b])
                    timing["chunks"][c] = (cols["_worker"], cols["_elapsed_s"], cols["_cpu_s"])
                    write_chunk(out_dir, c, cols, schema)
                bar.add(b - a, int(len(cols["converged"]) - sum(cols["converged"])))
            used = "serial" if todo else "none (every chunk was written before)"
        else:
            used = _run_dask(study, X, bounds, todo, out_dir, schema, bar, backend, workers, scheduler, log,
                             timing)
    finally:
        bar.close()
    # from the first chunk submitted to the last one written (the cluster's start and stop apart)
    timing["compute_s"] = (timing.get("compute_end", time.perf_counter()) - t_compute
                           - timing.get("cluster_start_s", 0.0))
    with hold_signals():
        nominal = evaluate_chunk(src, -1, -1, nominal_row(study)[None, :])  # from the design state, as a plain run
    from .analysis import analyse, write_outputs
    data = read_dataset(out_dir)
    summary = analyse(study, data, nominal)
    if study.source.overrides:  # --set, as `virtual-kc run` records it
        summary["overrides"] = [{"name": n, "value": v} for n, v in study.source.overrides]
    summary["engine"] = {"backend": used, "chunk_size": size, "chunks": len(bounds), "chunks_run": len(todo),
                         "chunks_skipped": skipped, "wall_s": time.perf_counter() - t0,
                         "compute_s": timing.get("compute_s"), "cluster_start_s": timing.get("cluster_start_s"),
                         "cluster_stop_s": timing.get("cluster_stop_s"),
                         # of which (serial: before the compute phase) building the study and loading the kernels
                         "warm_up_s": timing.get("warm_up_s"),
                         "client_write_s": timing.get("write_s"),
                         # per chunk run now: [chunk, worker process id, wall and CPU seconds spent on it]
                         "chunk_times": [[c, *t] for c, t in sorted(timing["chunks"].items())],
                         **({"workers": timing["workers"]} if "workers" in timing else {}),
                         **({"dashboard": timing["dashboard"]} if timing.get("dashboard") else {})}
    write_outputs(out_dir, study, data, summary, plots=report)
    conv = summary["variants"]["converged"]
    return StudyOutcome(out_dir, n, conv, len(bounds), len(todo), skipped, used, summary,
                        time.perf_counter() - t0, notes)


def _run_dask(study, X, bounds, todo, out_dir, schema, bar, backend, workers, scheduler, log, timing):
    t0 = time.perf_counter()  # the start-up: importing dask (~1 s the first time), the cluster, the warm-up
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as e:  # pragma: no cover - dask is in requirements.txt
        raise VirtualKCError(f"the Dask backends need dask[distributed] ({e}); use --serial") from None
    cluster = None
    dash = None
    if backend == "scheduler":
        client = Client(scheduler, timeout="20s")
        used = f"scheduler {scheduler}"
    else:
        nw = workers or usable_cores()
        try:
            import bokeh  # noqa: F401 - the dashboard needs it
            dash = ":0"
        except ImportError:
            dash = None
        import dask
        # the workers' statistical profiler samples every 10 ms from a second thread: about 10 %
        # of a variant's CPU time (benchmarks/study.py); the dashboard's profile page stays empty
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=nw, threads_per_worker=1, processes=True, dashboard_address=dash,
                                   host="127.0.0.1")
        client = Client(cluster)
        used = f"local cluster of {nw} worker processes"
    try:
        link = None
        if backend == "scheduler" or dash:
            try:
                link = client.dashboard_link
            except Exception:  # noqa: BLE001 - no dashboard (bokeh missing on the scheduler)
                link = None
        if cluster is not None:
            client.wait_for_workers(len(cluster.workers), timeout=120)
        timing["workers"] = len(client.nthreads())
        # every worker gets the study's texts and builds the study and loads the compiled kernels
        # now, in parallel, rather than in its first chunk (a worker that joins later does it in
        # its first chunk)
        tw = time.perf_counter()
        src = client.scatter(study.source, broadcast=True)
        client.run(warm_up, study.source)
        timing["warm_up_s"] = time.perf_counter() - tw
        timing["cluster_start_s"] = time.perf_counter() - t0
        if link:
            timing["dashboard"] = link
            log(f"virtual-kc study: Dask dashboard at {link}")
        futures = []
        for c in todo:
            a, b = bounds[c]
            futures.append(client.submit(evaluate_chunk, src, c, a, X[a:b], key=f"study-{study.source.digest[:12]}-"
                                         f"{c:06d}", pure=False, retries=2))
        written = set()
        for fut in as_completed(futures):
            cols = fut.result()
            c = cols["chunk"][0]
            if c in written:  # a chunk's result arrives once; never write it twice
                continue
            tw = time.perf_counter()
            write_chunk(out_dir, c, cols, schema)
            timing["write_s"] = timing.get("write_s", 0.0) + time.perf_counter() - tw
            written.add(c)
            timing["chunks"][c] = (cols["_worker"], cols["_elapsed_s"], cols["_cpu_s"])
            bar.add(len(cols["variant"]), int(len(cols["converged"]) - sum(cols["converged"])))
            fut.release()
        timing["compute_end"] = time.perf_counter()
    finally:
        ts = time.perf_counter()
        client.close()
        if cluster is not None:
            cluster.close()
        timing["cluster_stop_s"] = time.perf_counter() - ts
    return used


__all__ = ["run_study", "StudyOutcome", "StudyOutputError", "default_chunk_size", "chunk_bounds", "read_dataset",
           "write_chunk", "usable_cores"]
