"""The offline run: a test sequence on a model, written to a new run folder (no ROS needed).

A run is three things in a fixed order::

    open the sinks  ->  for step in iter_steps(...): every sink.write(step)  ->  close every sink

and the sinks are closed in a ``finally`` (on a failed step, an exception, Ctrl-C, or SIGTERM when
the caller turns it into :class:`RunTerminated`), so every file left behind is valid.

The run folder (default ``runs/<sequence>-<YYYYmmdd-HHMMSS>/``, never reused unless ``force``)::

    results.csv      one row per step (kc/rows.py); results.csv.partial while running
    summary.json     gradients (unit, fit window, R²), per-step solver statistics, status
    plots/*.png      channels against the swept inputs, gradient fits, heat maps
    report.html      one self-contained page: model, sequence, gradients, plots, 3D geometry
    model.yaml       copy of the model file used;  sequence.yaml: copy of the sequence file
    run.rrd          Rerun recording (rerun="file")
    bag/             MCAP recording (a rosbag2 bag, bag/bag_0.mcap), by virtual_kc.sinks.mcap_sink
                     when it is installed (mcap=True)

:func:`run_sequence` is the API the ROS rig node reuses (with ``extra_sinks``).
"""
from __future__ import annotations

import shutil
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from ..signals import RunTerminated, SignalHold, hold_signals  # noqa: F401 - RunTerminated re-exported
from ..errors import VirtualKCError
from ..report.run_report import ReportSink
from ..analysis.validity import summary_line
from ..kc.rows import static_load_text
from ..kc.run_meta import run_meta
from ..kc.runner import ON_FAILURE, iter_steps, resolve_model
from ..kc.sequence import Sequence
from ..kc.sequence_file import load_sequence
from ..sinks.side_process import start_side_processes

RUN_FILES = ("results.csv", "results.csv.partial", "summary.json", "summary.json.tmp", "report.html",
             "report.html.tmp", "model.yaml", "sequence.yaml", "run.rrd")
RUN_DIRS = ("plots", "bag", "corners")


class OutputExistsError(VirtualKCError):
    """The run folder exists and ``force`` was not given."""


#: The phases of :attr:`RunOutcome.timeline`, in order.
TIMELINE = ("started", "outputs_open", "first_step", "last_step", "outputs_closed")


@dataclass
class RunOutcome:
    """What a run did. ``exit_code``: 0 all steps converged, 1 a step failed (or none ran)."""

    run_dir: Path
    sequence: str
    model: str
    planned: int
    solved: int
    converged: int
    failed: list  # labels of the steps that did not converge
    status: str  # as in summary.json
    summary: dict
    files: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)  # run_meta(): with the CSV rows it determines summary.json
    # where the run's wall time went: time.monotonic() when each phase ended (keys in TIMELINE);
    # not in summary.json, which is a function of the rows and the metadata only
    timeline: dict = field(default_factory=dict)

    @property
    def all_converged(self) -> bool:
        return self.solved == self.planned and not self.failed

    @property
    def ok(self) -> bool:
        """Same as :attr:`all_converged`."""
        return self.all_converged

    @property
    def exit_code(self) -> int:
        return 0 if self.all_converged else 1


def make_mcap_sink(run_dir, model, sequence, *, meta=None):
    """The MCAP sink of a run: ``virtual_kc.sinks.mcap_sink.make_mcap_sink`` (imported lazily).

    Returns ``(sink, None)``, or ``(None, note)`` when that module is not installed. ``meta`` is
    :func:`virtual_kc.kc.run_meta.run_meta` (JSON); the sink stores it so that the recording alone
    (its rows are ``row_of(step)``) rebuilds ``results.csv`` and ``summary.json``.
    """
    try:
        from ..sinks import mcap_sink as mod
    except ImportError as e:
        if getattr(e, "name", None) not in (None, "virtual_kc.sinks.mcap_sink"):
            raise
        return None, "MCAP recording skipped: virtual_kc.sinks.mcap_sink is not installed"
    return mod.make_mcap_sink(Path(run_dir), model, sequence, meta=meta), None


def default_run_dir(sequence_name: str, root="runs") -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{sequence_name}-{stamp}"
    p, k = base, 2
    while p.exists():
        p = base.with_name(f"{base.name}-{k}")
        k += 1
    return p


def prepare_run_dir(run_dir: Path, force: bool, files=None, dirs=None) -> None:
    """Create ``run_dir``; an existing non-empty one only with ``force``, which removes only the
    ``files`` and ``dirs`` a run writes (default: those of ``virtual-kc run``)."""
    files = RUN_FILES if files is None else files
    dirs = RUN_DIRS if dirs is None else dirs
    if run_dir.exists():
        if not run_dir.is_dir():
            raise OutputExistsError(f"{run_dir} exists and is not a folder")
        if not force and any(run_dir.iterdir()):
            raise OutputExistsError(f"the run folder {run_dir} exists; give another --out or --force to reuse it")
        # --force: remove only what a run writes, never anything else in the folder
        for name in files:
            p = run_dir / name
            if p.is_file() or p.is_symlink():
                p.unlink()
        for name in dirs:
            p = run_dir / name
            if p.is_dir():
                shutil.rmtree(p)
    run_dir.mkdir(parents=True, exist_ok=True)


def copy_text(path: Path, text: str, source: str):
    header = f"# virtual_kc run copy of {source}\n"
    path.write_text(header + (text if text.endswith("\n") or not text else text + "\n"), encoding="utf-8")


def write_model_files(run_dir: Path, model) -> list:
    """``model.yaml`` and, for an axle, ``corners/<file>`` (the model's portable sources, see
    :mod:`virtual_kc.model.sources`): the run folder alone makes the model again. Returns the
    paths written."""
    from ..model.sources import portable_files
    written = []
    for name, text, origin in portable_files(model):
        path = run_dir / name
        path.parent.mkdir(parents=True, exist_ok=True)
        copy_text(path, text, origin)
        written.append(path)
    return written


class Progress:
    """A one-line progress bar on stderr (only drawn when ``enabled``)."""

    def __init__(self, total: int, enabled: bool, stream=None):
        self.total = max(1, total)
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.n = 0
        self.t0 = time.perf_counter()
        self._width = 0  # of the longest line drawn: a shorter one is padded to cover it

    def _draw(self, text: str):
        self.stream.write(f"\r{text:<{self._width}}")
        self.stream.flush()
        self._width = max(self._width, len(text))

    def note(self, text: str):
        """Say ``text`` on the bar's line until the next step (e.g. while the kernel compiles)."""
        if self.enabled:
            self._draw(f"[{'':<30}] {self.n}/{self.total} {text}")

    def update(self, step):
        self.n += 1
        if not self.enabled:
            return
        frac = min(1.0, self.n / self.total)
        bar = "#" * int(30 * frac)
        flag = "" if step.converged else " NOT CONVERGED"
        self._draw(f"[{bar:<30}] {self.n}/{self.total} {step.label[:40]:<40}{flag}")

    def close(self):
        if self.enabled:
            self.stream.write(f"\r{' ' * max(100, self._width)}\r")
            self.stream.flush()


def kernel_compile_note(solver_options=None) -> str | None:
    """What to say before the first step when it will compile the solver kernel (~30 s, once
    after set-up: see :mod:`virtual_kc.apps.kernel_cache`), else None."""
    if solver_options is not None and not getattr(solver_options, "compiled", True):
        return None
    from .kernel_cache import compile_note

    return compile_note()


def freeze_start_up_objects() -> None:
    """For a process that is the command's own (the ``virtual-kc`` and ``rig`` executables,
    which end with their run), just before the run: what the imports made lives as long as the
    process, so it is moved out of the garbage collector's full passes (``gc.freeze``), which
    would otherwise walk those ~10^5 objects again every few thousand steps (about 70 ms each).
    Not for a caller that goes on (``cli.main(argv)`` from Python does not call it)."""
    import gc

    gc.freeze()


def _remote_sink(side, factory: str, kwargs, *, with_row: bool = False, lazy: bool = False):
    """``factory(**kwargs)`` in the side process, or here if that process is gone (``with_row``,
    ``lazy``: see ``SideProcess.sink``)."""
    from ..sinks.side_process import SideProcessError, resolve_target

    try:
        return side.sink(factory, with_row=with_row, lazy=lazy, **kwargs)
    except SideProcessError:
        return resolve_target(factory)(**kwargs)


#: ``virtual-kc run`` records its MCAP bag in the side process from this many planned steps on:
#: ~0.6 ms less a step on the critical path; below it (the lateral sequence has 34 steps) the
#: in-process recorder is ~0.07 s quicker, its close overlapping the side process's plots.
REMOTE_MCAP_MIN_STEPS = 200


def _remote_mcap_sink(side, run_dir, model, sequence, meta):
    """The run's MCAP sink built in ``side`` from the model's and sequence's
    ``recording_subject`` (the model itself does not pickle); None when the MCAP sink is not
    installed (the caller's ``make_mcap_sink`` then says so)."""
    try:
        from ..sinks.mcap_sink import recording_subject
    except ImportError:
        return None
    return _remote_sink(side, "virtual_kc.sinks.mcap_sink:make_mcap_sink",
                        {"run_dir": run_dir, "subject": recording_subject(model, sequence), "meta": meta},
                        with_row=True)  # its status topic carries the CSV row: made here already


def _forwarding_mcap_sink(side, run_dir, model, sequence, meta, context):
    """The rig's MCAP sink in ``side``, fed the bytes its publisher makes here
    (:class:`~virtual_kc.sinks.mcap_sink.ForwardingMcapSink`); None when the MCAP sink is not
    installed or the side process is gone (the caller then records here)."""
    from ..sinks.side_process import SideProcessError

    try:
        from ..sinks.mcap_sink import forwarding_mcap_sink
    except ImportError:
        return None
    try:
        return forwarding_mcap_sink(side, run_dir, model=model, sequence=sequence,
                                    context=context, meta=meta)
    except SideProcessError:
        return None


def run_sequence(sequence_path_or_obj, *, model=None, out_dir=None, force: bool = False, on_failure: str = "stop",
                 extra_sinks=(), mcap: bool = True, rerun="file", rerun_address=None, exaggerate: float = 20.0,
                 progress=None,
                 plots: bool = True, solver_options=None, runs_root="runs",
                 side_processes=False, modes: bool = False, overrides=()) -> RunOutcome:
    """Run a test sequence and write its run folder (see the module docstring).

    ``sequence_path_or_obj``: a sequence file name/path or a :class:`Sequence`. ``model``: None
    (the sequence's model), a model file name/path, or a SuspensionModel. ``out_dir``: the run
    folder (default ``<runs_root>/<sequence>-<YYYYmmdd-HHMMSS>``); an existing non-empty folder is
    an :class:`OutputExistsError` unless ``force`` (which removes only the files a run writes).
    ``on_failure``: "stop" ends the run at the first failed step, "continue" goes on.
    ``extra_sinks``: more sinks (open/write/close context managers), written after the built-in
    ones and closed with them. ``mcap``: record the MCAP bag if the MCAP sink is installed (else a note
    in summary.json), in ``bag/``. ``rerun``: "file" (run.rrd), None/False (none) or a RerunSink mode ("spawn",
    "connect", "serve"); ``rerun_address``: the viewer address for "connect". ``progress``: None = a bar on stderr when it is a TTY, True/False to force.
    ``side_processes``: True to record the Rerun file and render the plots and the drawing in two
    child processes (:mod:`virtual_kc.sinks.side_process`), started now, so that their imports and
    rendering use the other CPU core (the ``rig`` and ``virtual-kc run`` do; the same files), or
    the list :func:`start_side_processes` returned earlier. The run closes them. ``modes``: every
    step also reports its natural frequencies as channels (:data:`virtual_kc.analysis.modes.MODE_CHANNELS`;
    the model needs masses, docs/modes.md). ``overrides``: ``--set`` pairs ``(name, value text)``
    (:func:`virtual_kc.kc.trim.apply_overrides`), recorded in the metadata and the report.

    Raises :class:`~virtual_kc.errors.ConfigError` (bad sequence/model) and OutputExistsError
    before anything runs; KeyboardInterrupt and RunTerminated after closing every sink. A failed
    step is not an exception: see ``RunOutcome.exit_code``.
    """
    timeline = {"started": time.monotonic()}
    if on_failure not in ON_FAILURE:
        raise ValueError(f"on_failure must be one of {ON_FAILURE}, got {on_failure!r}")
    seq = sequence_path_or_obj if isinstance(sequence_path_or_obj, Sequence) else load_sequence(sequence_path_or_obj)
    from ..kc.runner import resolve_design
    from ..kc.trim import apply_overrides
    seq = apply_overrides(seq, overrides)
    mdl = resolve_model(model, seq)
    seq.check_model(mdl)
    seq = resolve_design(seq, mdl)  # Fz_N: design -> the model's wheel load at design height
    if modes:
        from ..analysis.modes import require_masses
        require_masses(mdl)
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(seq.name, runs_root)
    prepare_run_dir(run_dir, force)
    write_model_files(run_dir, mdl)
    text = seq.text
    if seq.overrides:  # the copy says how the run changed it (summary.json and the report say it too)
        text = "".join(f"# run with --set {n}={v}\n" for n, v in seq.overrides) + text
    copy_text(run_dir / "sequence.yaml", text, seq.file)

    notes = [f"model warning: {w}" for w in getattr(mdl, "load_warnings", ())]  # summary.json, the report, the CLI
    started = datetime.now().astimezone().isoformat(timespec="seconds")
    # the MCAP note must be in the metadata, which is fixed before the first step
    mcap_missing = False
    if mcap:
        try:
            import importlib.util
            mcap_missing = importlib.util.find_spec("virtual_kc.sinks.mcap_sink") is None
        except (ImportError, ValueError):
            mcap_missing = True
        if mcap_missing:
            notes.append("MCAP recording skipped: virtual_kc.sinks.mcap_sink is not installed")
    else:
        notes.append("MCAP recording not requested")
    if not rerun:
        notes.append("Rerun recording not requested")
    if seq.parameters:
        notes.append("model.yaml is the base model; the parameters " + ", ".join(seq.parameters)
                     + " modify it per step as the sequence says")
    meta = run_meta(mdl, seq, run_dir=str(run_dir), on_failure=on_failure, started=started, notes=notes)

    if side_processes is True:
        sides = start_side_processes(rerun == "file" or rerun is True, plots)
    else:
        sides = list(side_processes or ())
    try:
        return _run(seq=seq, mdl=mdl, run_dir=run_dir, meta=meta, notes=notes, mcap=mcap and not mcap_missing,
                    rerun=rerun, rerun_address=rerun_address, exaggerate=exaggerate, extra_sinks=extra_sinks,
                    plots=plots, progress=progress, on_failure=on_failure, solver_options=solver_options,
                    sides=sides, timeline=timeline, modes=modes)
    finally:
        for side in sides:  # closed already, unless the run failed before it started
            side.close()


def _run(*, seq, mdl, run_dir, meta, notes, mcap, rerun, rerun_address, exaggerate, extra_sinks, plots, progress,
         on_failure, solver_options, sides, timeline, modes=False) -> RunOutcome:
    """The body of :func:`run_sequence`, once the inputs are checked and the folder prepared."""
    sinks = []
    from ..sinks.csv_sink import CsvSink
    sinks.append(CsvSink(run_dir / "results.csv"))
    if mcap:
        remote = None
        if sides and meta["planned_steps"] >= REMOTE_MCAP_MIN_STEPS:
            # a long run's recorder runs in the side process beside the Rerun file, off the
            # critical path (docs/performance.md "Per-step output cost"). With no ROS publisher
            # (``virtual-kc run``) it gets the step (pickled once for both) and encodes it there:
            # about 0.4 ms a step. The rig sets a publish context: its publisher serializes every
            # message here anyway, so the recorder is sent those bytes and only writes and
            # compresses the chunks there (ForwardingMcapSink). A short run's stays here, where
            # closing it overlaps the side process's plots
            from ..sinks.ros_messages import current_context
            ctx = current_context()
            if ctx is None:
                remote = _remote_mcap_sink(sides[0], run_dir, mdl, seq, meta)
            else:
                remote = _forwarding_mcap_sink(sides[0], run_dir, mdl, seq, meta, ctx)
        mcap_sink = remote if remote is not None else make_mcap_sink(run_dir, mdl, seq, meta=meta)[0]
        if mcap_sink is not None:
            sinks.append(mcap_sink)
    if rerun:
        from ..analysis.geometry import design_geometry
        mode = "file" if rerun is True else str(rerun)
        kw = {"path": run_dir / "run.rrd"} if mode == "file" else {}
        if mode == "connect" and rerun_address:
            kw["address"] = rerun_address
        kw.update(mode=mode, design=design_geometry(mdl), exaggerate=exaggerate,
                  recording_name=f"{seq.name} on {mdl.name}")
        if sides and mode == "file":  # rerun is imported there, not here
            # lazy: its steps go to the side process with the next request (the recorder's), or
            # up to 16 requests together, not in a send of their own each (SideProcess.sink)
            sinks.append(_remote_sink(sides[0], "virtual_kc.sinks.rerun_sink:RerunSink", kw, lazy=True))
        else:
            from ..sinks.rerun_sink import RerunSink
            sinks.append(RerunSink(**kw))
    sinks.extend(extra_sinks)
    report = ReportSink(run_dir, model=mdl, sequence=seq, meta=meta, plots=plots, csv_path=run_dir / "results.csv",
                        renderers=sides)
    sinks.append(report)

    planned = meta["planned_steps"]  # = seq.n_steps (which expands every step again)
    bar = Progress(planned, sys.stderr.isatty() if progress is None else bool(progress))
    failed = []
    solved = converged = 0
    try:
        with ExitStack() as stack:
            for side in sides:  # closed after everything they host or render
                stack.enter_context(side)
            # entered first so that it closes last: the summary is built from the closed CSV
            stack.enter_context(report)
            for s in sinks[:-1]:
                stack.enter_context(s)
            stack.callback(bar.close)
            stack.callback(lambda: timeline.setdefault("last_step", time.monotonic()))  # none, or interrupted
            timeline["outputs_open"] = time.monotonic()
            note = kernel_compile_note(solver_options)
            if note:  # the first step will take ~30 s: say why
                bar.note(note)
            steps = iter_steps(mdl, seq, on_failure=on_failure, solver_options=solver_options, modes=modes)
            hold = stack.enter_context(SignalHold()).body  # last in: restored before the sinks close
            while True:
                # SIGINT/SIGTERM are held back while a step is solved and handed to every sink:
                # every sink gets the step, or none does, and the signal's exception is never
                # raised inside the solver's compiled kernel (which would turn it into a
                # SystemError); it is delivered between two steps.
                with hold:
                    step = next(steps, None)
                    if step is None:
                        timeline["last_step"] = time.monotonic()
                        break
                    timeline.setdefault("first_step", time.monotonic())
                    for s in sinks:
                        s.write(step)
                solved += 1
                if step.converged:
                    converged += 1
                else:
                    failed.append(step.label)
                bar.update(step)
    finally:
        timeline["outputs_closed"] = time.monotonic()
        files = {"run_dir": run_dir}
        for name in ("results.csv", "summary.json", "report.html", "run.rrd", "bag", "model.yaml",
                     "sequence.yaml"):
            if (run_dir / name).exists():
                files[name] = run_dir / name
    summary = report.summary or {}
    return RunOutcome(run_dir=run_dir, sequence=seq.name, model=mdl.name, planned=planned, solved=solved,
                      converged=converged, failed=failed, status=summary.get("status", ""), summary=summary,
                      files=files, notes=notes + report.notes, meta=meta, timeline=timeline)




def print_run_outcome(out, prefix: str = "") -> None:
    """What ``virtual-kc run`` (and the rig, with ``prefix`` "rig: ") prints after a run."""
    print(f"{prefix}{out.sequence} on {out.model}: {out.converged}/{out.planned} steps converged ({out.status})")
    sl = out.summary.get("static_load") or {}
    if sl:
        print(f"  {static_load_text(out.summary)}")
        if sl.get("warning"):
            print(f"  WARNING: {sl['warning']}")
    for key, g in sorted((out.summary.get("gradients") or {}).items()):
        if g.get("groups"):
            vals = ", ".join(f"{','.join(f'{b}={e[b]:g}' for b in g['by'])}: "
                             + (f"{e['value']:.4g}" if e["value"] is not None else "-") for e in g["groups"])
            print(f"  {key} [{g['unit']}]: {vals}")
        else:
            v = g.get("value")
            r2 = g.get("r2")
            print(f"  {key} = " + (f"{v:.4g} {g['unit']}" if v is not None else f"- ({g.get('status')})")
                  + (f" (R2 {r2:.5f}, {g['n_points']} points)" if r2 is not None else ""))
    near = [n for n in out.notes if "near-mechanism" in n]
    for f in (out.summary.get("steps") or {}).get("failures", []):
        # a failure of the first step of a model with a near-mechanism: the likely cause, named
        hint = (f" (likely cause: {near[0][near[0].index('a near-mechanism'):]})"
                if near and int(f["step"]) == 0 else "")
        print(f"  FAILED step {f['step']} {f['label']}: {f['message']}{hint}")
    for n in out.notes:
        print(f"  note: {n}")
    line = summary_line(out.summary)
    if line:
        print(f"  {line}")
    print(f"  -> {out.run_dir}")


__all__ = ["run_sequence", "print_run_outcome", "freeze_start_up_objects", "start_side_processes", "RunOutcome", "TIMELINE", "RunTerminated", "OutputExistsError", "make_mcap_sink", "default_run_dir",
           "Progress", "kernel_compile_note"]
