"""``virtual-kc``: the umbrella command line of virtual_kc (no ROS needed for run and validate).

    virtual-kc run --sequence S [--model M] [--out DIR] [--force] [--on-failure stop|continue]
                   [--set NAME=VALUE ...] [--no-mcap] [--no-rerun] [--exaggerate N] [--debug]
    virtual-kc validate FILE [FILE ...] [--kind model|sequence]
    virtual-kc modes --model M [--sequence S [--step LABEL] [--every-step]] [--out DIR] ...
    virtual-kc study STUDY [--out DIR] [--workers N | --scheduler ADDRESS | --serial] [--resume]
                     [--set NAME=VALUE ...]
    virtual-kc --version
    virtual-kc export ...    (virtual_kc.recording.export)
    virtual-kc replay ...    (virtual_kc.ros.replay)

Exit codes: 0 every step converged (validate: every file OK); 1 a step failed (or the run
stopped on an unexpected error); 2 bad input (a ConfigError or a bad option: ONE line
``virtual-kc: error: <message>`` on stderr, the traceback only with ``--debug``); 130 Ctrl-C
(SIGINT); 143 SIGTERM. Interrupted runs still close every file they write.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
import traceback
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_SIGINT, EXIT_SIGTERM = 0, 1, 2, 130, 143
PROG = "virtual-kc"


def _error(msg: str) -> None:
    print(f"{PROG}: error: {msg}", file=sys.stderr)


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


SET_HELP = ("override a base value or a sweep bound of the sequence (repeatable): Fz_N=4367, "
            "Fz_N=design (the wheel load at design height), sweep.Fy_N.to=6000 (docs/sequences.md)")


def _parser() -> argparse.ArgumentParser:
    from . import __version__
    p = argparse.ArgumentParser(prog=PROG, description="virtual K&C rig for passenger-car suspensions")
    p.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = p.add_subparsers(dest="command")  # argparse lists every command in the usage line
    r = sub.add_parser("run", help="run a test sequence offline and write a run folder")
    what = r.add_mutually_exclusive_group(required=True)
    what.add_argument("--sequence", "-s", help="test sequence: a path or a bundled name (e.g. lateral)")
    what.add_argument("--commands", metavar="RUN_FOLDER",
                      help="rebuild the full answer of every command of a live session (rig --live) offline")
    what.add_argument("--measured", metavar="FILE",
                      help="re-run a measured test (CSV, Parquet, .mat) along its own input path (docs/correlation.md)")
    r.add_argument("--map", metavar="MAP.yaml", help="with --measured: the channel map of a vendor's file")
    r.add_argument("--model", "-m", help="model file (default: the sequence's model)")
    r.add_argument("--out", "-o", help="run folder (default runs/<sequence>-<YYYYmmdd-HHMMSS>/)")
    r.add_argument("--force", action="store_true", help="reuse an existing run folder (removes only run files)")
    r.add_argument("--on-failure", choices=("stop", "continue"), default="stop",
                   help="after a step that does not converge: stop the run (default) or go on")
    r.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                   help=SET_HELP)
    r.add_argument("--no-mcap", action="store_true", help="do not record the MCAP bag (bag/bag_0.mcap)")
    r.add_argument("--no-rerun", action="store_true", help="do not record run.rrd")
    r.add_argument("--no-plots", action="store_true", help="write no plots and no report.html (faster)")
    r.add_argument("--exaggerate", type=float, default=20.0, metavar="N",
                   help="magnification of the deflections in the Rerun view (default 20)")
    r.add_argument("--progress", choices=("auto", "on", "off"), default="auto",
                   help="progress bar on stderr (auto: only when stderr is a terminal)")
    r.add_argument("--modes", action="store_true",
                   help="also report each step's natural frequencies as channels (the model needs masses)")
    r.add_argument("--debug", action="store_true", help="show tracebacks")
    c = sub.add_parser("compare", help="compare runs and measured tests: gradients, channels, overlaid plots "
                                       "(docs/correlation.md)")
    c.add_argument("sources", nargs="+", metavar="SOURCE", help="run folders and measured test files (2 or more)")
    c.add_argument("--map", metavar="MAP.yaml", help="the channel map of the measured files in a vendor's names")
    c.add_argument("--against", type=int, default=1, metavar="K", help="the baseline: the K-th source (default 1)")
    c.add_argument("--out", "-o", help="output folder (default runs/compare-<YYYYmmdd-HHMMSS>/)")
    c.add_argument("--no-plots", action="store_true", help="write no plots")
    c.add_argument("--debug", action="store_true", help="show tracebacks")
    fi = sub.add_parser("fit", help="fit a model's parameters to measured K&C tests (docs/correlation.md)")
    fi.add_argument("fit", help="fit file (YAML)")
    fi.add_argument("--out", "-o", help="fit folder (default runs/fit-<name>-<YYYYmmdd-HHMMSS>/)")
    _engine_options(fi)
    fi.add_argument("--resume", action="store_true", help="go on with the interrupted fit in --out")
    fi.add_argument("--force", action="store_true", help="reuse an existing --out folder")
    fi.add_argument("--no-plots", action="store_true", help="no plots in the before-and-after comparison")
    fi.add_argument("--debug", action="store_true", help="show tracebacks")
    v = sub.add_parser("validate", help="load model files or test sequences and report OK or the error")
    v.add_argument("files", nargs="+", help="model files or sequences (paths or bundled names)")
    v.add_argument("--kind", choices=("auto", "model", "sequence", "study"), default="auto")
    v.add_argument("--debug", action="store_true")
    mo = sub.add_parser("modes", help="natural frequencies and mode shapes at an equilibrium (docs/modes.md)")
    mo.add_argument("--model", "-m", help="model file (default: the sequence's model)")
    mo.add_argument("--sequence", "-s", help="take the equilibrium from this test sequence")
    mo.add_argument("--step", help="label of the sequence step (default: its first step)")
    mo.add_argument("--every-step", action="store_true", help="modes at every step of the sequence, tracked")
    mo.add_argument("--out", "-o", help="output folder (default runs/modes-<name>-<YYYYmmdd-HHMMSS>/)")
    mo.add_argument("--force", action="store_true", help="reuse an existing folder (removes only the files it writes)")
    mo.add_argument("--wheel-load-N", type=float, default=4709.0, metavar="F",
                    help="without a sequence: static vertical wheel load at the contact patch (default 4709 N)")
    mo.add_argument("--tyre-rate-N-per-mm", type=float, default=None, metavar="K",
                    help="vertical tyre spring at the contact patch (default: none, the wheel is free)")
    mo.add_argument("--modes", type=int, default=6, metavar="N", help="modes drawn and animated (default 6)")
    mo.add_argument("--no-rerun", action="store_true", help="do not write modes.rrd")
    mo.add_argument("--no-report", action="store_true", help="do not write report.html")
    mo.add_argument("--debug", action="store_true", help="show tracebacks")
    st = sub.add_parser("study", help="run a design study (DOE, tolerance Monte Carlo, sensitivity) on Dask")
    st.add_argument("study", help="study file: a path or a bundled name (e.g. hardpoint_tolerance)")
    st.add_argument("--out", "-o", help="study folder (default runs/study-<name>-<YYYYmmdd-HHMMSS>/)")
    _engine_options(st)
    st.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                    help=SET_HELP + "; in a study: in every sequence that has NAME (design: the nominal model's)")
    st.add_argument("--resume", action="store_true", help="finish the study in --out, skipping the chunks written")
    st.add_argument("--no-plots", action="store_true", help="write no plots and no report.html")
    st.add_argument("--progress", choices=("auto", "on", "off"), default="auto",
                    help="progress bar on stderr (auto: only when stderr is a terminal)")
    st.add_argument("--debug", action="store_true", help="show tracebacks")
    sub.add_parser("export", help="export a recording (see virtual-kc export --help)", add_help=False)
    from .maps.commands import add_subcommands as add_map_subcommands  # export-maps, export-fmu (docs/fmu.md)
    add_map_subcommands(sub)
    sub.add_parser("replay", help="replay a recording on ROS topics (see virtual-kc replay --help)", add_help=False)
    return p


def _engine_options(p) -> None:
    """--workers N | --scheduler ADDRESS | --serial: where a study's or a fit's variants run."""
    eng = p.add_mutually_exclusive_group()
    eng.add_argument("--workers", type=int, metavar="N",
                     help="worker processes of the local Dask cluster (default: the usable cores)")
    eng.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786)")
    eng.add_argument("--serial", action="store_true", help="no Dask: one chunk after the other in this process")


def main(argv=None) -> int:
    own_process = argv is None  # the executable: this process ends with the command
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("export", "replay"):
        return _delegate(argv[0], argv[1:])
    p = _parser()
    args = p.parse_args(argv)
    if args.command is None:
        p.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    if args.command == "run":
        args.own_process = own_process
        return _run(args)
    if args.command == "modes":
        return _modes(args)
    if args.command == "study":
        return _study(args)
    if args.command == "compare":
        return _compare(args)
    if args.command == "fit":
        return _fit(args)
    if args.command in ("export-maps", "export-fmu"):
        return _export_maps(args)
    return _validate(args)


def _export_maps(args) -> int:
    from .maps import commands
    export = commands.export_maps if args.command == "export-maps" else commands.export_fmu
    text, rc = _guarded(args, lambda: export(args), "an FMU is written whole or not at all, a maps folder is "
                                                    "complete once its grid.json is written")
    if rc is not None:
        return rc
    print(text)
    return EXIT_OK


def _compare(args) -> int:
    from .report.compare import compare, load_sources, write_compare
    try:
        if len(args.sources) < 2:
            raise ValueError("compare needs at least two sources (run folders or measured test files)")
        sources = load_sources(args.sources, args.map)
        cmp = compare(sources, against=args.against - 1)
        out = Path(args.out) if args.out else Path("runs") / f"compare-{time.strftime('%Y%m%d-%H%M%S')}"
        write_compare(cmp, out, plots=not args.no_plots)
    except Exception as e:  # noqa: BLE001 - one line (the traceback with --debug)
        return _failed(e, args.debug)
    base = cmp.sources[cmp.baseline]
    print(f"compared {len(cmp.sources)} sources against {base.label}:")
    for r in cmp.gradient_rows:
        vals = "  ".join(f"{s.label} {_g(r.get(s.label))}" for s in cmp.sources)
        print(f"  {(r['wheel'] + '.') if r['wheel'] else ''}{r['gradient']}: {vals}")
    print(f"  -> {out}")
    return 0


def _fit(args) -> int:
    def call():
        from .study.fit import run_fit
        from .study.fit_spec import load_fit
        problem = load_fit(args.fit)
        backend = "serial" if args.serial else "scheduler" if args.scheduler else "local"
        return run_fit(problem, out_dir=args.out, backend=backend, workers=args.workers, scheduler=args.scheduler,
                       resume=args.resume, force=args.force, plots=not args.no_plots)
    out, rc = _guarded(args, call, "the fit folder keeps its checkpoint: go on with --resume")
    if out is None:
        return rc
    print(f"fit {out.result['name']}: cost {out.result['cost_nominal']:.6g} -> {out.result['cost']:.6g} "
          f"({out.result['evaluations']} evaluations, {out.result['wall_s']:.1f} s, {out.result['backend']})")
    for p in out.result["parameters"]:
        ci = ("" if p["ci_low"] is None else f" [{p['ci_low']:.6g}, {p['ci_high']:.6g}]")
        flag = "" if p["identifiable"] else f"  ({p.get('reason', '')})"
        print(f"  {p['name']} = {p['value']:.6g}{ci} {p['unit']}{flag}")
    print(f"  -> {out.out_dir}")
    return out.exit_code


def _g(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def _delegate(cmd: str, argv) -> int:
    mod = {"export": "virtual_kc.recording.export", "replay": "virtual_kc.ros.replay"}[cmd]
    try:
        import importlib
        m = importlib.import_module(mod)
    except ImportError as e:
        if getattr(e, "name", None) and not mod.startswith(e.name) and e.name != mod:
            _error(f"{cmd} needs {e.name}, which is not installed ({_one_line(e)})")
        else:
            _error(f"{cmd} is not available: {mod} is not installed")
        return EXIT_BAD_INPUT
    import inspect
    kw = {"prog": f"{PROG} {cmd}"} if "prog" in inspect.signature(m.main).parameters else {}
    rc = m.main(list(argv), **kw)
    return int(rc or 0)


def _failed(e: Exception, debug: bool) -> int:
    """One line on stderr (the traceback with --debug) and the exit code: bad input
    (VirtualKCError, ValueError) 2, anything else an internal error 1."""
    from .errors import VirtualKCError
    if debug:
        traceback.print_exc()
    if isinstance(e, (VirtualKCError, ValueError)):
        _error(_one_line(e))
        return EXIT_BAD_INPUT
    _error(f"internal error: {type(e).__name__}: {_one_line(e)} (run with --debug for the traceback)")
    return EXIT_FAILED


def _run(args) -> int:
    if args.commands is not None:  # a live session's commands (virtual_kc.apps.commands_run)
        return _run_commands(args)
    # first: the side process imports rerun and matplotlib while this one imports the solver
    from .sinks.side_process import side_processes_for

    with side_processes_for(rerun_file=not args.no_rerun, plots=not args.no_plots) as sides:
        return _run_with(args, sides)


def _run_commands(args) -> int:
    from .apps.commands_run import run_commands

    out, rc = _guarded(args, lambda: run_commands(args.commands, out_dir=args.out, force=args.force),
                       "the files written so far are closed")
    if out is None:
        return rc
    print(f"{PROG} run --commands: {out['commands']} commands: {out['answered']} answered, "
          f"{out['not_converged']} not converged, {out['rejected']} rejected; plant answers compared with the "
          f"recording: {out['plant_compared']}, differing: {out['plant_differ']}; run folder {out['out']}")
    return 0 if out["plant_differ"] == 0 else EXIT_FAILED


def _guarded(args, call, kept: str, bad_input=()):
    """``call()`` with SIGTERM raising RunTerminated. Returns ``(result, None)``, or ``(None, exit
    code)`` after one error line (``kept`` says what the interrupted command leaves behind)."""
    from .errors import VirtualKCError
    from .signals import RunTerminated

    def on_term(signum, frame):
        raise RunTerminated()

    try:
        old = signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not in the main thread
        old = None
    try:
        return call(), None
    except KeyboardInterrupt:
        _error(f"interrupted (SIGINT); {kept}")
        return None, EXIT_SIGINT
    except RunTerminated:
        _error(f"terminated (SIGTERM); {kept}")
        return None, EXIT_SIGTERM
    except (VirtualKCError, ValueError) + tuple(bad_input) as e:
        if args.debug:
            traceback.print_exc()
        _error(_one_line(e))
        return None, EXIT_BAD_INPUT
    except Exception as e:  # noqa: BLE001 - one line, the traceback with --debug
        if args.debug:
            traceback.print_exc()
        _error(f"internal error: {type(e).__name__}: {_one_line(e)} (run with --debug for the traceback)")
        return None, EXIT_FAILED
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _run_with(args, sides) -> int:
    from .apps.run import freeze_start_up_objects, print_run_outcome, run_sequence

    progress = {"auto": None, "on": True, "off": False}[args.progress]
    if getattr(args, "own_process", False):
        freeze_start_up_objects()

    from .kc.trim import parse_set

    sequence = args.sequence
    if args.measured is not None:
        try:
            sequence = _measured_sequence(args)
        except Exception as e:  # noqa: BLE001 - one line (the traceback with --debug)
            return _failed(e, args.debug)
    elif args.map is not None:
        return _failed(ValueError("--map goes with --measured (the channel map of a measured test)"), args.debug)
    out, rc = _guarded(args, lambda: run_sequence(
        sequence, model=args.model, out_dir=args.out, force=args.force, on_failure=args.on_failure,
        mcap=not args.no_mcap, rerun=None if args.no_rerun else "file", exaggerate=args.exaggerate,
        progress=progress, plots=not args.no_plots, side_processes=sides, modes=args.modes,
        overrides=parse_set(args.overrides)),
        "the files written so far are closed and valid")
    if out is None:
        return rc
    print_run_outcome(out)
    return out.exit_code


def _measured_sequence(args):
    """The measured test of ``--measured`` (and ``--map``) as a sequence; ``--model`` is needed."""
    from .measurement import load_measured
    if args.model is None:
        raise ValueError("--measured needs --model (the model to run along the measured input path)")
    mt = load_measured(args.measured, args.map)
    print(f"measured test {args.measured}: {mt.n_samples} samples driven by {mt.driving_input}"
          + (f" (map {args.map})" if args.map else ""))
    return mt.sequence()


def _modes(args) -> int:
    try:
        if args.model is None and args.sequence is None:
            raise ValueError("give --model M (or --sequence S, whose model is used)")
        if args.modes < 1:
            raise ValueError(f"--modes must be at least 1, got {args.modes}")
        from .apps.modes_run import print_outcome, run_modes
        out = run_modes(args.model, args.sequence, step=args.step, every_step=args.every_step, out_dir=args.out,
                        force=args.force, wheel_load_N=args.wheel_load_N, tyre_rate_N_per_mm=args.tyre_rate_N_per_mm,
                        n_report=args.modes, rerun=not args.no_rerun, report=not args.no_report)
    except KeyboardInterrupt:
        _error("interrupted (SIGINT)")
        return EXIT_SIGINT
    except Exception as e:  # noqa: BLE001 - one line, the traceback with --debug
        return _failed(e, args.debug)
    print_outcome(out)
    return EXIT_OK


def _study(args) -> int:
    if args.workers is not None and args.workers < 1:
        _error("--workers: expected a whole number of worker processes, 1 or more")
        return EXIT_BAD_INPUT
    if args.resume and not args.out:
        _error("--resume: give the study folder to finish with --out DIR")
        return EXIT_BAD_INPUT
    backend = "serial" if args.serial else ("scheduler" if args.scheduler else "local")

    def call():
        from .study.engine import run_study
        from .kc.trim import parse_set
        return run_study(args.study, out_dir=args.out, backend=backend, workers=args.workers,
                         scheduler=args.scheduler, resume=args.resume, overrides=parse_set(args.overrides),
                         progress={"auto": None, "on": True, "off": False}[args.progress], report=not args.no_plots)

    out, rc = _guarded(args, call, "the chunks written so far are kept (finish with --resume --out DIR)",
                       bad_input=(OSError,))
    if out is None:
        return rc
    s = out.summary
    v = s["variants"]
    print(f"{s['study']} on {s['model']}: {v['converged']}/{v['total']} variants converged "
          f"({out.backend}; {out.chunks_run} chunks run, {out.chunks_skipped} skipped; {out.wall_s:.1f} s)")
    if s.get("overrides"):
        print("  --set " + " ".join(f"{o['name']}={o['value']}" for o in s["overrides"]))
    for name, e in s["responses"].items():
        st = e["stats"]
        if st.get("n"):
            print(f"  {name} [{e['unit']}]: nominal {e['nominal']:.5g}, mean {st['mean']:.5g}, std "
                  f"{(st['std'] or 0):.3g}, p5..p95 {st['percentiles']['p5']:.5g} .. {st['percentiles']['p95']:.5g}")
        else:
            print(f"  {name} [{e['unit']}]: no converged value")
    for f in v["failures"][:5]:
        print(f"  NOT CONVERGED variant {f['variant']}: {f['message']}")
    print(f"  -> {out.out_dir}")
    return out.exit_code


def _kind_of(name: str):
    """``(kind, parsed)`` of a file to validate: its kind from its fields (else from the folder it
    was found in), and ``(path, data, text)`` of the one parse, which the validation reuses (a large
    file is read once), or None when it did not parse (the real load reports why)."""
    from .model.yamlio import load_yaml
    from .resources import resolve_resource
    default = {"test_sequences": "sequence", "config": "model", "studies": "study"}
    for kind in ("test_sequences", "config", "studies"):
        try:
            path = resolve_resource(name, kind)
        except (FileNotFoundError, ValueError):
            continue
        try:
            data, text = load_yaml(path)
        except Exception:  # noqa: BLE001 - the real load reports it
            return default[kind], None
        parsed = (path, data, text)
        if isinstance(data, dict):
            if "phases" in data:
                return "sequence", parsed
            if "hardpoints" in data or "corners" in data:
                return "model", parsed
            if "evaluate" in data or "factors" in data:
                return "study", None
        return default[kind], parsed
    return "sequence", None


def _validate(args) -> int:
    from .errors import VirtualKCError
    rc = EXIT_OK
    for name in args.files:
        kind, parsed = _kind_of(name) if args.kind == "auto" else (args.kind, None)
        try:
            if kind == "study":
                from .study.spec import load_study, n_variants
                st = load_study(name)
                print(f"OK: study {st.name} ({st.file}; {n_variants(st.design, st.factors)} variants of "
                      f"{st.model.name}, {len(st.factors)} factors, {st.design.kind}; responses "
                      f"{', '.join(r.name for r in st.responses)})")
            elif kind == "model":
                from .model.loading import load_model, model_from_data
                m = model_from_data(parsed[1], str(parsed[0]), parsed[2]) if parsed else load_model(name)
                print(f"OK: model {m.name} ({m.file}; {len(m.entities)} elements, {len(m.bushings)} bushings, "
                      f"{m.n_unknowns} unknowns)")
                for w in m.load_warnings:
                    print(f"  warning: {w}")
            else:
                from .kc.sequence_file import load_sequence, sequence_from_data
                s = sequence_from_data(parsed[1], str(parsed[0]), parsed[2]) if parsed else load_sequence(name)
                m = s.load_model()
                s.check_model(m)
                print(f"OK: sequence {s.name} ({s.file}; {s.n_steps} steps on {m.name}; reports "
                      f"{', '.join(r.key for r in s.reports) or 'no gradients'})")
                for w in m.load_warnings:
                    print(f"  warning: {w}")
        except (VirtualKCError, ValueError) as e:
            if args.debug:
                traceback.print_exc()
            _error(_one_line(e))
            rc = EXIT_BAD_INPUT
    return rc


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
