"""Build and evaluate the variants of a study, one chunk at a time.

:class:`VariantBuilder` turns a row of factor values into a model: a perturbation of the study's
validated, frozen base model (:meth:`SuspensionModel.with_parts`, one re-assembly, no YAML), about
0.5 ms for a hardpoint variant of the paper's double wishbone.

:func:`evaluate_chunk` runs every variant of a chunk through the study's sequences with the same
step loop semantics as ``virtual-kc run`` (:mod:`virtual_kc.kc.runner`: its load plan, the
solver, the global equilibrium check of :mod:`virtual_kc.kc.stream`, the gradient fits of
:mod:`virtual_kc.kc.gradients`). Warm starts chain **within a chunk**: step k of a variant starts
from step k of the previous variant of the chunk (a nearby model under the same load), falling
back to the variant's own previous step and then to the design state. The first variant of a
chunk is solved exactly as a plain run solves it. So a chunk's responses are a pure function of
the study and of the chunk's variant indices: every backend gives the same bits.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..kc.gradients import fit_one
from ..kc.runner import LoadPlan
from ..kc.stream import EQUILIBRIUM_TOLERANCE
from ..model.curves import add_curves
from ..model.elements import DIRECTIONS
from ..solver.friction import fresh_state, layout_of
from ..analysis.result import solve
from ..solver.loads import to_action

_CACHE = {}  # StudySource digest -> (Study, ChunkEvaluator), one per worker process


class VariantBuilder:
    """Factor values (one design row) -> a variant of the study's base model."""

    def __init__(self, study):
        self.study = study
        self.model = study.model
        self.rod_parts = study.rod_parts
        self._bidx = {b.name: k for k, b in enumerate(self.model.bushings)}
        self._ridx = {s.name: k for k, s in enumerate(self.model.spring_rods)}
        self._bars = {b.name: b for b in self.model.anti_roll_bars}

    def build(self, values, params=()):
        """The variant model for ``values`` (design row) and the sequence parameters ``params``
        ((ParameterSpec, value), ...). Raises ValueError for a variant that cannot be built."""
        m = self.model
        hp = {}
        bus = None
        rods = None
        rod_scale = {}
        for f, v in zip(self.study.factors, values):
            v = float(v)
            if f.kind == "hardpoint":
                if v != 0.0:
                    p, axis = f.target
                    cur = hp.get(p)
                    if cur is None:
                        cur = np.array(m.hardpoints[p], dtype=float)
                        hp[p] = cur
                    cur[axis] += v
            elif f.kind == "bushing_rate":
                if not v > 0:
                    raise ValueError(f"factor {f.name}: rate scale {v!r} is not positive")
                if v != 1.0:
                    bus = list(m.bushings) if bus is None else bus
                    for n in f.target:
                        k = self._bidx[n]
                        bus[k] = _scaled_bushing(bus[k], v, f.part, f.directions)
            elif f.kind == "rod_rate":
                if not v > 0:
                    raise ValueError(f"factor {f.name}: rate scale {v!r} is not positive")
                if v != 1.0:
                    rod_scale[f.target[0]] = rod_scale.get(f.target[0], 1.0) * v
            elif f.kind == "bar_rate":
                if not v > 0:
                    raise ValueError(f"factor {f.name}: rate scale {v!r} is not positive")
                if v != 1.0:
                    bus = list(m.bushings) if bus is None else bus
                    bar = self._bars[f.target[0]]
                    k = self._bidx[bar.torsion_bushing]
                    curves = list(bus[k].curves)
                    curves[bar.twist_direction] = curves[bar.twist_direction].scaled(v)
                    bus[k] = replace(bus[k], curves=tuple(curves))
            elif f.kind == "rod_preload":
                if v != 0.0:
                    rods = list(m.spring_rods) if rods is None else rods
                    k = self._ridx[f.target[0]]
                    rods[k] = replace(rods[k], preload_N=rods[k].preload_N + v)
            elif f.kind == "friction_scale":
                if not v > 0:
                    raise ValueError(f"factor {f.name}: friction scale {v!r} is not positive")
                if v != 1.0:
                    for n in f.target:
                        if n in self._bidx:
                            bus = list(m.bushings) if bus is None else bus
                            k = self._bidx[n]
                            bus[k] = replace(bus[k], friction=tuple(replace(e, limit=e.limit * v, mu=e.mu * v)
                                                                    for e in bus[k].friction))
                        else:
                            rods = list(m.spring_rods) if rods is None else rods
                            k = self._ridx[n]
                            fr = rods[k].friction
                            rods[k] = replace(rods[k], friction=replace(fr, limit=fr.limit * v, mu=fr.mu * v))
            else:  # the parser rejects unknown kinds; this is a guard for a new one
                raise ValueError(f"factor {f.name}: unknown kind {f.kind!r}")
        bscales = []
        for p, v in params:
            if v == 1.0:
                continue
            if p.kind == "rod_rate_scale":
                rod_scale[p.options["rod"]] = v  # applied after the factor's scale
                bscales.append(None)
            else:
                bscales.append((p, v))
        for rod, v in rod_scale.items():
            rods = list(m.spring_rods) if rods is None else rods
            k = self._ridx[rod]
            base, stops = self.rod_parts[rod]
            for f, fv in zip(self.study.factors, values):  # a factor's scale first, then the sequence's
                if f.kind == "rod_rate" and f.target[0] == rod and float(fv) != 1.0:
                    base = base.scaled(float(fv))
            for p, pv in params:
                if p.kind == "rod_rate_scale" and p.options["rod"] == rod and pv != 1.0:
                    base = base.scaled(pv)
            axial = base
            for s in stops:
                axial = add_curves(axial, s)
            rods[k] = replace(rods[k], axial=axial)
        for item in bscales:
            if item is None:
                continue
            p, v = item
            bus = list(m.bushings) if bus is None else bus
            g = p.options["group"]
            for k, b in enumerate(bus):
                if g == "all" or b.group == g:
                    bus[k] = _scaled_bushing(b, v, p.options["part"], p.options["directions"])
        return m.with_parts(hardpoints=hp or None, bushings=bus, spring_rods=rods)


def _scaled_bushing(b, factor, part, directions):
    return replace(b, curves=tuple(c.scaled(factor, part) if d in directions else c
                                   for c, d in zip(b.curves, DIRECTIONS)))


class _Plan:
    """One evaluation's steps, loads and fits, prepared once per worker."""

    def __init__(self, evaluation, model):
        seq = evaluation.sequence
        self.seq = seq
        self.specs = seq.steps()
        lp = LoadPlan(model, seq)
        self.loads = [lp.load_case(s.inputs, s.load_at) for s in self.specs]
        self.params = list(seq.parameters.values())
        self.param_keys = [tuple(sorted((k, repr(v)) for k, v in p.options.items())) for p in self.params]
        self.responses = evaluation.responses
        # resolved as virtual-kc run resolves them: per wheel, per bar or for the axle on an axle
        from .spec import gradient_specs, geometry_names
        specs = gradient_specs(seq, model)
        self.fits = {r.name: specs[r.gradient][1] for r in evaluation.responses if r.gradient}
        self.step_of = {s.label: j for j, s in enumerate(self.specs)}
        # the geometry metrics cost an exact Jacobian per step: only when a response needs them
        geometry = geometry_names(model)
        wanted = {r.channel for r in evaluation.responses if not r.gradient}
        for f in self.fits.values():
            wanted.update((f["channel"], f["regressor"], f["input"], *(t[0] for t in f.get("terms", ()))))
        self.needs_geometry = bool(wanted & geometry)


class ChunkEvaluator:
    def __init__(self, study):
        self.study = study
        self.builder = VariantBuilder(study)
        self.plans = [_Plan(e, study.model) for e in study.evaluations]

    def evaluate(self, first_index: int, values) -> dict:
        """Columns (lists) for the variants ``first_index ..`` with design rows ``values``."""
        st = self.study
        values = np.asarray(values, dtype=float).reshape(-1, len(st.factors))
        cols = {"variant": [], **{f.name: [] for f in st.factors}, **{r.name: [] for r in st.responses},
                "converged": [], "iterations": [], "message": []}
        warm = [[None] * len(p.specs) for p in self.plans]
        for k, row in enumerate(values):
            resp, ok, its, msg = self._variant(row, warm)
            cols["variant"].append(first_index + k)
            for f, v in zip(st.factors, row):
                cols[f.name].append(float(v))
            for r in st.responses:
                cols[r.name].append(resp.get(r.name, math.nan))
            cols["converged"].append(ok)
            cols["iterations"].append(its)
            cols["message"].append(msg)
        return cols

    def _variant(self, row, warm):
        resp = {}
        its = 0
        problems = []
        models = {}
        for e, plan in enumerate(self.plans):
            rows = []
            channels = [None] * len(plan.specs)
            prev = None
            for j, spec in enumerate(plan.specs):
                values = tuple(float(spec.inputs[p.name]) for p in plan.params)
                # the model of this variant under these sequence parameters (shared by the
                # evaluations whose parameters mean the same)
                key = tuple((p.kind, plan.param_keys[k], v) for k, (p, v) in enumerate(zip(plan.params, values)))
                m = models.get(key)
                if m is None:
                    try:
                        m = self.builder.build(row, tuple(zip(plan.params, values)))
                    except ValueError as ex:
                        return {}, False, its, f"variant not built: {ex}"
                    models[key] = m
                res, n = _solve_step(m, plan.loads[j], warm[e][j], None if spec.from_rest else prev)
                its += n
                ok = bool(res.converged)
                if ok:
                    prev = res
                    warm[e][j] = res
                    if not res.balanced(EQUILIBRIUM_TOLERANCE):
                        ok = False
                        problems.append(f"{plan.seq.name}/{spec.label}: failed the global equilibrium check")
                else:
                    problems.append(f"{plan.seq.name}/{spec.label}: {res.message}")
                r = dict(spec.inputs)
                r["converged"] = "true" if ok else "false"
                if ok:
                    ch = res.channels if plan.needs_geometry else res.kc_channels
                    r.update(ch)
                    channels[j] = ch
                rows.append(r)
            for rsp in plan.responses:
                if rsp.gradient:
                    g = fit_one(plan.fits[rsp.name], rows)
                    v = g.get("value")
                    if v is None:
                        problems.append(f"{rsp.name}: {g.get('status')}")
                    resp[rsp.name] = math.nan if v is None else float(v)
                else:
                    ch = channels[plan.step_of[rsp.step]]
                    resp[rsp.name] = math.nan if ch is None else float(ch[rsp.channel])
        return resp, not problems, its, "; ".join(problems)


def _solve_step(m, load, across, within):
    """Solve one step: from ``across`` (the same step of the previous variant of the chunk), else
    as a plain run does (``within``: the variant's previous converged step, or None; from the
    design state when a start from another model does not converge)."""
    n = 0
    fs = None
    if layout_of(m) is not None:
        # friction: the state is this variant's own, carried along its path (its previous
        # step's), whichever state the iteration starts from
        fs = within.friction if within is not None and within.friction_start is not None \
            and within.friction_start.model is m else fresh_state(m)
    if across is not None:
        # The previous variant's state under the same load, carried over to this model: the
        # loads' application points are re-resolved on this model (so the solver sees the same
        # load structure and ramps nothing) and its Jacobian serves as the first chord. Newton
        # then corrects the state for the perturbation; convergence is judged on this model's
        # own equations, to the solver's tolerances.
        across = replace(across, model=m, action=to_action(m, load))
        res = solve(m, load, start=across, friction_state=fs)
        n += res.iterations
        if res.converged:
            return res, n
    res = solve(m, load, start=within, friction_state=fs)
    n += res.iterations
    own = None if within is None else (within.model if within.friction_start is None else within.friction_start.model)
    if not res.converged and within is not None and own is not m:
        res = solve(m, load, start=None, friction_state=fs)
        n += res.iterations
    if not res.converged and within is not None and across is not None:
        res = solve(m, load, start=None, friction_state=fs)
        n += res.iterations
    return res, n


def solve_step(m, load, across=None, within=None):
    """``(result, Newton iterations)`` of one step of a variant, warm-started as a study does:
    from ``across`` (the same step of a nearby variant), else from ``within`` (this variant's
    previous converged step), else from the design state (see the module docstring)."""
    return _solve_step(m, load, across, within)


def _evaluator(source) -> ChunkEvaluator:
    """The study of ``source`` and its evaluator, built once per process."""
    key = source.digest
    ev = _CACHE.get(key)
    if ev is None:
        from .spec import study_from_source
        ev = ChunkEvaluator(study_from_source(source))
        _CACHE.clear()
        _CACHE[key] = ev
    return ev


def evaluate_chunk(source, chunk_index: int, first_index: int, values) -> dict:
    """The task a worker runs: the study rebuilt once per process from ``source`` (a
    :class:`~virtual_kc.study.spec.StudySource`), then the chunk's columns."""
    import os
    import time
    t0, c0 = time.perf_counter(), time.process_time()
    ev = _evaluator(source)
    cols = ev.evaluate(first_index, values)
    cols["chunk"] = [int(chunk_index)] * len(cols["variant"])
    # not written to the dataset (timing is not a response): where and how long the chunk ran
    cols["_worker"] = os.getpid()
    cols["_elapsed_s"] = time.perf_counter() - t0
    cols["_cpu_s"] = time.process_time() - c0
    return cols


def warm_up(source) -> dict:
    """Make this process ready to evaluate chunks of the study of ``source``: the study built
    (:func:`evaluate_chunk` then finds it), the solver's and the post-processing's compiled kernels
    loaded, by evaluating the nominal variant once (its result is dropped; every chunk starts its
    warm starts afresh, so this changes no response). The engine runs it on every worker before
    the compute phase, so a worker's first chunk costs what the others do. Returns
    ``{"pid", "seconds", "cpu_s"}``."""
    import os
    import time
    from .spec import nominal_row
    t0, c0 = time.perf_counter(), time.process_time()
    ev = _evaluator(source)
    ev.evaluate(-1, nominal_row(ev.study)[None, :])
    return {"pid": os.getpid(), "seconds": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


__all__ = ["solve_step", "VariantBuilder", "ChunkEvaluator", "evaluate_chunk", "warm_up"]
