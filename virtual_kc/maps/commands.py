"""``virtual-kc export-maps`` and ``virtual-kc export-fmu`` (docs/fmu.md): their options and what
they run; :mod:`virtual_kc.cli` adds them to its subcommands."""
from __future__ import annotations

import sys
import time

from .load_tables import DEFAULT_LEVELS, DEFAULT_LOAD_RACK_NODES, DEFAULT_LOAD_TRAVEL_NODES, check_levels
from .maps import (DEFAULT_RACK_MM, DEFAULT_RACK_NODES, DEFAULT_TRAVEL_MM, DEFAULT_TRAVEL_NODES, grid_axes,
                   load_grid_axes, read_maps, tabulate, write_maps)


def add_grid_options(p) -> None:
    p.add_argument("--travel-mm", nargs=2, type=float, default=list(DEFAULT_TRAVEL_MM), metavar=("MIN", "MAX"),
                   help=f"every wheel's travel range (default {DEFAULT_TRAVEL_MM[0]:g} {DEFAULT_TRAVEL_MM[1]:g} mm)")
    p.add_argument("--travel-nodes", type=int, default=DEFAULT_TRAVEL_NODES, metavar="N",
                   help=f"nodes along each wheel's travel (default {DEFAULT_TRAVEL_NODES})")
    p.add_argument("--rack-mm", nargs=2, type=float, default=list(DEFAULT_RACK_MM), metavar=("MIN", "MAX"),
                   help=f"rack travel range, models with a rack (default {DEFAULT_RACK_MM[0]:g} {DEFAULT_RACK_MM[1]:g} mm)")
    p.add_argument("--rack-nodes", type=int, default=DEFAULT_RACK_NODES, metavar="N",
                   help=f"nodes along the rack travel (default {DEFAULT_RACK_NODES})")
    p.add_argument("--load-levels", type=int, default=DEFAULT_LEVELS, metavar="K",
                   help=f"load levels per load channel in +-its amplitude, odd, zero among them (default "
                        f"{DEFAULT_LEVELS}; 0: no load tables, the loads enter through the slopes only)")
    p.add_argument("--load-travel-nodes", type=int, default=DEFAULT_LOAD_TRAVEL_NODES, metavar="N",
                   help=f"the load tables' nodes along each wheel's travel (default {DEFAULT_LOAD_TRAVEL_NODES})")
    p.add_argument("--load-rack-nodes", type=int, default=DEFAULT_LOAD_RACK_NODES, metavar="N",
                   help=f"the load tables' nodes along the rack travel (default {DEFAULT_LOAD_RACK_NODES})")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


def add_subcommands(sub) -> None:
    em = sub.add_parser("export-maps", help="tabulate a model on a grid of wheel and rack travel: K&C maps "
                                            "(docs/fmu.md)")
    em.add_argument("--model", "-m", required=True, help="model file: a path or a bundled name")
    em.add_argument("--out", "-o", required=True, help="maps folder (grid.json and the CSV tables)")
    add_grid_options(em)
    ef = sub.add_parser("export-fmu", help="build an FMI 2.0 co-simulation FMU of a model's K&C maps (docs/fmu.md)")
    what = ef.add_mutually_exclusive_group(required=True)
    what.add_argument("--model", "-m", help="model file: a path or a bundled name (tabulated first)")
    what.add_argument("--maps", metavar="DIR", help="a maps folder written by export-maps")
    ef.add_argument("--out", "-o", required=True, help="the FMU file (e.g. kc.fmu)")
    ef.add_argument("--maps-out", metavar="DIR", help="with --model: also write the maps to DIR")
    ef.add_argument("--no-equations", action="store_true",
                    help="with --model: leave the model's own equations out of the FMU (by default it "
                         "holds them and solves them at every step, the maps its fallback)")
    ef.add_argument("--start-with-maps", action="store_true",
                    help="with --model: the FMU holds the equations, but its parameter use_model_equations "
                         "starts false, so the maps answer (a bounded step cost, for hard real time) until "
                         "the importer sets it")
    add_grid_options(ef)


def _progress(stream):
    state = {"t": 0.0}

    def show(done, total):
        now = time.monotonic()
        if stream.isatty() and (now - state["t"] > 0.2 or done == total):
            state["t"] = now
            print(f"\r  {done}/{total} nodes", end="\n" if done == total else "", file=stream, flush=True)
    return show


def _tabulated(args, model=None):
    from ..model.loading import load_model
    model = load_model(args.model) if model is None else model
    axes = grid_axes(model, args.travel_mm, args.travel_nodes, args.rack_mm, args.rack_nodes)
    check_levels(args.load_levels)
    load_axes = load_grid_axes(model, axes, args.load_travel_nodes, args.load_rack_nodes) if args.load_levels else None
    return tabulate(model, axes, progress=_progress(sys.stderr), load_axes=load_axes, load_levels=args.load_levels)


def _grid_text(maps) -> str:
    text = " x ".join(f"{a.name} {a.values[0]:g}..{a.values[-1]:g} ({a.size})" for a in maps.axes)
    lt = maps.loads
    if lt is None:
        return text + "; no load tables"
    return text + (f"; load tables: {len(lt.fractions)} levels per channel on "
                   + " x ".join(str(a.size) for a in lt.axes) + " nodes")


def export_maps(args) -> str:
    maps = _tabulated(args)
    out = write_maps(maps, args.out)
    return (f"maps of {maps.model_name}: {len(maps.nodes())} nodes, {_grid_text(maps)}, "
            f"{maps.tabulate_s:.1f} s\n  -> {out}")


def export_fmu(args) -> str:
    from .equations import equations_unsupported
    from .fmu import build_fmu, model_identifier
    model = None
    if args.start_with_maps and args.no_equations:  # before the tabulation's minutes
        raise ValueError("--start-with-maps and --no-equations: choose one (the first keeps the equations, "
                         "switched off; the second leaves them out)")
    if args.maps is not None:
        if args.maps_out:
            raise ValueError("--maps-out goes with --model (with --maps the maps are already written)")
        for flag, given in (("--no-equations", args.no_equations), ("--start-with-maps", args.start_with_maps)):
            if given:
                raise ValueError(f"{flag} goes with --model (an FMU of --maps holds the maps alone)")
        maps = read_maps(args.maps)
        equations = "without the model's equations (they come with --model)"
    else:
        from ..model.loading import load_model
        model = load_model(args.model)
        maps = _tabulated(args, model)
        if args.maps_out:
            write_maps(maps, args.maps_out)
        why = equations_unsupported(model)
        if args.no_equations or why:
            equations = "without the model's equations (" + ("--no-equations" if args.no_equations else why) + ")"
            if args.start_with_maps:
                equations += "; --start-with-maps has nothing to switch"
            model = None
        elif args.start_with_maps:
            equations = ("with the model's equations, switched off (parameter use_model_equations starts false: "
                         "the maps answer until it is set)")
        else:
            equations = ("with the model's equations, solved at every step (parameter use_model_equations, "
                         "default true; the maps answer where they do not converge)")
    out = build_fmu(maps, args.out, model=model, equations_start=not args.start_with_maps)
    return (f"FMU {model_identifier(maps.model_name)} (FMI 2.0 co-simulation) of {maps.model_name}: "
            f"{len(maps.nodes())} nodes, {_grid_text(maps)}; {equations}\n  -> {out}")
