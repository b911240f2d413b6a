"""Run a test sequence on a model: one :class:`~virtual_kc.kc.stream.StepRecord` per step.

:func:`iter_steps` is the one loop every front end uses (the offline ``virtual-kc run``, the ROS
rig node): a generator, so a caller can stop it, publish each step as it comes, or feed it to
sinks. Each step is warm-started from the previous converged step (the solver then ramps only
the increment), except in ``from_rest`` phases, which start every step from the design state.

The load structure is the same for every step of a run (the same point loads, zero when unused;
the wheel pad present all run when the sequence uses ``wheel_travel_mm``), so that warm starts
really ramp only the increment.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from types import MappingProxyType
from typing import Iterator

import numpy as np

from ..analysis.result import solve
from ..solver import LoadCase, PointLoad, SolverOptions
from ..errors import ConfigError
from .inputs import WHEEL_INPUT_KINDS, input_order, input_spec, split_input
from .sequence import ExplicitStep, Phase, Sequence
from .sequence_file import load_sequence
from .trim import DESIGN, DESIGN_INPUT
from .stream import StepRecord, step_record

ON_FAILURE = ("stop", "continue")
NM_TO_NMM = 1000.0  # the one unit conversion of sequence inputs (N*m -> N*mm)


def compliance_function():
    """The wheel-centre compliance of a result (every wheel's on an axle: (6 W, 6 W)), or None
    when :mod:`virtual_kc.analysis.compliance` is not there."""
    try:
        from ..analysis.compliance import wheel_compliance_matrix
    except ImportError:
        return None
    return wheel_compliance_matrix


class ModelVariants:
    """The model for each distinct set of parameter values of a sequence, built once and cached.

    ``rod_rate_scale`` parameters are applied to the model's YAML source (the rod's axial curve
    gets a ``scale``), ``bushing_scale`` ones with :meth:`SuspensionModel.with_bushing_scale`, in
    the order the sequence declares them.
    """

    def __init__(self, model, sequence: Sequence):
        self.model = model
        self.params = list(sequence.parameters.values())
        self._cache = {}

    def get(self, inputs) -> object:
        if not self.params:
            return self.model
        key = tuple(float(inputs[p.name]) for p in self.params)
        m = self._cache.get(key)
        if m is None:
            m = self._build(key)
            self._cache[key] = m
        return m

    def _build(self, values):
        m = self.model
        rods = [(p, v) for p, v in zip(self.params, values) if p.kind == "rod_rate_scale" and v != 1.0]
        if rods:
            m = _with_rod_scales(m, {p.options["rod"]: v for p, v in rods})
        for p, v in zip(self.params, values):
            if p.kind == "bushing_scale" and v != 1.0:
                m = m.with_bushing_scale(v, p.options["group"], p.options["part"], p.options["directions"])
        return m

    def __len__(self):
        return len(self._cache)


def _with_rod_scales(model, scales: dict):
    from ..model.loading import model_from_data
    from ..model.yamlio import parse_yaml_text
    data = parse_yaml_text(model.source_text, model.file)
    own = data.get("spring_rods") if isinstance(data, dict) else None
    if not isinstance(own, dict) or any(rod not in own for rod in scales):
        return _with_rod_part_scales(model, scales)  # an axle's corner rods (spring_L): not in this file
    for rod, f in scales.items():
        spec = data["spring_rods"][rod]
        axial = spec["axial"]
        if isinstance(axial, dict):
            axial = type(axial)(axial)
            if hasattr(spec["axial"], "key_lines"):
                axial.key_lines = dict(spec["axial"].key_lines)
                axial.line = spec["axial"].line
            axial["scale"] = float(axial.get("scale", 1.0)) * f
        else:
            axial = {"type": "linear", "rate": float(axial) * f}
        spec["axial"] = axial
    return model_from_data(data, model.file, model.source_text)


def _with_rod_part_scales(model, scales: dict):
    """Rods whose YAML is not the model file's own (an axle's corners: ``spring_L`` is the corner
    file's ``spring`` with the corner's suffix): the rod's axial characteristic without its stops,
    from the file it was read from (:func:`virtual_kc.model.sources.rod_parts`), scaled, its stops
    added again; the preload force is kept (as a study's rate factor does)."""
    from ..model.curves import add_curves
    from ..model.sources import rod_parts
    parts = rod_parts(model)
    rods = list(model.spring_rods)
    for k, s in enumerate(rods):
        if s.name in scales:
            base, stops = parts[s.name]
            axial = base.scaled(scales[s.name])
            for st in stops:
                axial = add_curves(axial, st)
            rods[k] = replace(s, axial=axial)
    return model.with_parts(spring_rods=tuple(rods))


class LoadPlan:
    """Turns a step's inputs into a :class:`LoadCase` with the run's constant load structure.

    Every wheel of the model gets a point load at each of the sequence's load points (zero when
    unused), in wheel order, so that the structure is the same in every step."""

    def __init__(self, model, sequence: Sequence):
        self.model = model
        self.sequence = sequence
        self.keys = list(sequence.load_points)
        self.points = {w.name: [self._point(la, w) for la in self.keys] for w in model.wheels}
        # which wheels each input addresses (unprefixed: all)
        self.targets = {}
        for n in sequence.inputs:
            spec = input_spec(n)
            if spec is None or spec.kind not in WHEEL_INPUT_KINDS:
                continue
            pre = split_input(n)[0]
            self.targets[n] = (spec, tuple(w.name for w in (model.wheels_addressed(pre) if pre else model.wheels)))

    def _point(self, la, wheel):
        if la == "contact_patch":
            return wheel.contact_patch
        if la == "centre":
            return wheel.centre
        p = tuple(float(v) for v in la)  # a point of the left wheels; a right wheel gets its mirror image
        return p if wheel.side == "left" or not self.model.is_axle else (p[0], -p[1], p[2])

    def load_case(self, inputs, load_at) -> LoadCase:
        """The solver's :class:`LoadCase` for one step (converts N*m to N*mm: the only place)."""
        model = self.model
        F = {w.name: {k: np.zeros(3) for k in self.keys} for w in model.wheels}
        M = {w.name: {k: np.zeros(3) for k in self.keys} for w in model.wheels}
        travel = {w.name: 0.0 for w in model.wheels}
        for name, value in inputs.items():
            t = self.targets.get(name)
            if t is None:
                continue
            spec, wheels = t
            for wn in wheels:
                if spec.kind == "travel":
                    travel[wn] += float(value)
                    continue
                at = "centre" if spec.at == "centre" else load_at
                if spec.kind == "force":
                    F[wn][at][spec.axis] += value
                else:
                    M[wn][at][spec.axis] += value * NM_TO_NMM
        loads = tuple(PointLoad(w.carrier, p, tuple(float(v) for v in F[w.name][k]),
                                tuple(float(v) for v in M[w.name][k]))
                      for w in model.wheels for k, p in zip(self.keys, self.points[w.name]))
        tr = None
        if self.sequence.displacement_control:
            tr = travel[model.wheel.name] if not model.is_axle else travel
        rack = float(inputs.get("rack_mm", 0.0))
        if "swa_deg" in inputs and model.steering is not None:  # the commanded rack travel: swa c / 360
            rack += float(inputs["swa_deg"]) / model.steering.swa_per_mm()
        return LoadCase(loads=loads, rack_mm=rack,
                        preload_factor=float(inputs.get("preload_factor", 1.0)), wheel_travel_mm=tr,
                        **({"steering_wheel_torque_Nm": float(inputs.get("swt_Nm", 0.0))}
                           if getattr(model.steering, "free", False) else {}))


def load_case(model, sequence: Sequence, inputs, load_at) -> LoadCase:
    """The solver's :class:`LoadCase` for one step (see :meth:`LoadPlan.load_case`)."""
    return LoadPlan(model, sequence).load_case(inputs, load_at)


def iter_steps(model, sequence, *, on_failure: str = "stop", solver_options: SolverOptions | None = None,
               compliance: bool = True, modes: bool = False) -> Iterator[StepRecord]:
    """Solve ``sequence`` on ``model`` step by step, yielding a :class:`StepRecord` per step.

    ``model``: a :class:`~virtual_kc.model.model.SuspensionModel`, a model file name/path, or None
    for the sequence's own model. ``sequence``: a :class:`~virtual_kc.kc.sequence.Sequence` or a
    sequence file name/path. Every step starts from the previous converged step (warm start),
    ``from_rest`` steps from the design state (and so does a step whose sequence parameters changed
    the model, when the warm start from the other model's state does not converge: noted in
    ``StepRecord.extra["warm_start_failed"]``). A step that does not converge is yielded with
    ``converged=False``; then ``on_failure="stop"`` ends the iteration and ``"continue"`` goes on,
    the next step starting again from the last converged state.

    ``StepRecord.compliance_6x6`` holds the wheel-centre compliance matrix of each converged step
    (NaN for a failed one) when :mod:`virtual_kc.analysis.compliance` is available and ``compliance``
    is true. ``StepRecord.extra["direction"]`` is ``up``, ``down``, ``hold`` or ``step``. With
    ``modes`` (the model needs masses) every step also gets the natural-frequency channels of
    :data:`virtual_kc.analysis.modes.MODE_CHANNELS` (Hz; NaN for a step that did not converge).
    Raises :class:`~virtual_kc.errors.ConfigError` before the first step if the sequence cannot
    run on the model.
    """
    if on_failure not in ON_FAILURE:
        raise ValueError(f"on_failure must be one of {ON_FAILURE}, got {on_failure!r}")
    seq = sequence if isinstance(sequence, Sequence) else load_sequence(sequence)
    model = resolve_model(model, seq)
    seq.check_model(model)
    seq = resolve_design(seq, model)  # base Fz_N: design -> the model's wheel load at design height
    options = solver_options or SolverOptions()
    comp = compliance_function() if compliance else None
    modal = None
    if modes:
        from ..analysis.modes import require_masses, mode_channels
        require_masses(model)
        modal = mode_channels
    variants = ModelVariants(model, seq)
    plan = LoadPlan(model, seq)
    specs = seq.steps()
    return _iterate(specs, variants, plan, options, comp, on_failure, modal)


def iter_results(model, sequence, *, on_failure: str = "stop", solver_options: SolverOptions | None = None):
    """Like :func:`iter_steps` but yields ``(StepSpec, SolveResult, extra)``: the solver's results
    themselves, for algorithms that need the state (e.g. :func:`virtual_kc.analysis.modes.modes`)."""
    if on_failure not in ON_FAILURE:
        raise ValueError(f"on_failure must be one of {ON_FAILURE}, got {on_failure!r}")
    seq = sequence if isinstance(sequence, Sequence) else load_sequence(sequence)
    model = resolve_model(model, seq)
    seq.check_model(model)
    seq = resolve_design(seq, model)  # base Fz_N: design -> the model's wheel load at design height
    return _results(seq.steps(), ModelVariants(model, seq), LoadPlan(model, seq), solver_options or SolverOptions(),
                    on_failure)


def _iterate(specs, variants, plan, options, comp, on_failure, modal=None):
    for spec, res, extra in _results(specs, variants, plan, options, on_failure):
        rec = step_record(spec.index, spec.label, spec.phase, spec.inputs, res, compliance=compliance_of(comp, res),
                          extra={"direction": spec.direction, "load_at": _load_at_text(spec.load_at), **extra})
        if modal is not None:
            rec = replace(rec, channels={**rec.channels, **modal(res if rec.converged else None)})
        yield rec


def _results(specs, variants, plan, options, on_failure):
    prev = None  # last converged result
    for spec in specs:
        m = variants.get(spec.inputs)
        load = plan.load_case(spec.inputs, spec.load_at)
        start = None if spec.from_rest else prev
        res = solve(m, load, start=start, options=options)
        extra = {}
        if not res.converged and start is not None and _model_of(start) is not m:
            # A parameter changed the model: the solver ramps loads, not a model change, so a warm
            # start from another model's state can stall (its line search rejects the first full
            # Newton step). Solve that step again from the design state.
            retry = solve(m, load, start=None, options=options)
            extra["warm_start_failed"] = f"{res.iterations} iterations: {res.message}; solved again from rest"
            res = retry
        yield spec, res, extra
        if res.converged:
            prev = res
        elif on_failure == "stop":
            return


def _model_of(res):
    """The model a result was solved for: a friction model's result holds the model of its
    friction state (:mod:`virtual_kc.solver.friction`), the model as loaded."""
    st = res.friction_start
    return res.model if st is None else st.model


def compliance_of(comp, res):
    """The wheel-centre compliance ``comp(res)`` of a converged result (every wheel's on an axle:
    (6 W, 6 W)), NaN of that shape when it did not converge or the tangent is singular; None
    without ``comp``."""
    if comp is None:
        return None
    if res.converged:
        try:
            return np.asarray(comp(res), float)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            pass
    n = 6 * len(res.model.wheels)
    return np.full((n, n), np.nan)


def _load_at_text(la) -> str:
    return la if isinstance(la, str) else "[" + ", ".join(f"{v:g}" for v in la) + "]"


def resolve_model(model, seq: Sequence):
    """A model object from ``model`` (object, file name/path) or, if None, the sequence's; in the
    rig's free-wheel mode (a sequence that sets ``swt_Nm``) a steering model's free variant
    (``with_steering_free``, docs/steering.md)."""
    if model is None:
        model = seq.load_model()
    elif isinstance(model, (str, Path)):
        from ..model.loading import load_model
        model = load_model(model)
    if "swt_Nm" in seq.inputs and getattr(model, "steering", None) is not None:
        return model.with_steering_free()
    return model




def design_loads(model, seq) -> dict:
    """``{wheel name: N}``: the wheel load each wheel's spring preloads hold at zero wheel travel
    (the pad force with every wheel's pad at travel 0), at the base rack travel, preload factor
    and parameters of ``seq``. A ConfigError when that step does not converge."""
    keep = {n: seq.base_value(n) for n in seq.inputs
            if n in seq.parameters or split_input(n)[1] in ("rack_mm", "preload_factor")}
    base = {"wheel_travel_mm": 0.0, **keep}
    phase = Phase("design", "", (), (ExplicitStep("design", MappingProxyType({}), None),), MappingProxyType({}),
                  (), False, 0, 1, True, "contact_patch")
    probe = replace(seq, base=MappingProxyType(base), phases=(phase,), inputs=tuple(base), reports=(),
                    load_points=("contact_patch",), displacement_control=True, design=(), overrides=())
    rec = next(iter_steps(model, probe, compliance=False), None)
    if rec is None or not rec.converged:
        why = rec.message if rec is not None else "no step"
        raise ConfigError(seq.file, seq.lines.get(DESIGN_INPUT), f"{DESIGN_INPUT}: {DESIGN}",
                          f"no equilibrium of the model {model.name!r} at zero wheel travel ({why})",
                          "a model whose spring preloads hold the wheels at design height")
    return {w.name: float(rec.channels[model.channel_prefix(w) + "pad_force_N"]) for w in model.wheels}


def resolve_design(seq, model):
    """``seq`` with ``design`` replaced by the model's design loads (:func:`design_loads`);
    ``seq`` itself when it has none. The result remembers the loads (``Sequence.design_loads``)."""
    if not seq.design:
        return seq
    loads = design_loads(model, seq)
    vals = list(loads.values())
    base = {k: v for k, v in seq.base.items() if k not in seq.design}
    if max(vals) - min(vals) <= 1e-6 * max(1.0, max(abs(v) for v in vals)):
        base[DESIGN_INPUT] = sum(vals) / len(vals)
        inputs = seq.inputs
    else:  # wheels of different design loads: one input per wheel
        others = [n for n in seq.inputs if split_input(n)[1] == DESIGN_INPUT and n != DESIGN_INPUT]
        in_phases = any(DESIGN_INPUT in ph.set or any(s.input == DESIGN_INPUT for s in ph.sweeps)
                        or any(n == DESIGN_INPUT for n, _ in ph.for_each)
                        or any(DESIGN_INPUT in st.inputs for st in ph.explicit) for ph in seq.phases)
        if others or in_phases:
            raise ConfigError(seq.file, seq.lines.get(DESIGN_INPUT), f"{DESIGN_INPUT}: {DESIGN}",
                              "wheels of different design loads (" + ", ".join(f"{w} {v:.1f} N" for w, v in loads.items())
                              + f") and {DESIGN_INPUT} also given per wheel or in a phase",
                              f"{DESIGN_INPUT}: {DESIGN} only in base, or the per-wheel loads as numbers")
        for w, v in loads.items():
            base[f"{w}.{DESIGN_INPUT}"] = v
        used = (set(seq.inputs) - {DESIGN_INPUT} - set(seq.parameters)) | {f"{w}.{DESIGN_INPUT}" for w in loads}
        inputs = input_order(used) + tuple(seq.parameters)
    return replace(seq, base=MappingProxyType(base), inputs=inputs, design=(),
                   design_loads=MappingProxyType(loads))


__all__ = ["iter_steps", "iter_results", "design_loads", "resolve_design", "load_case", "LoadPlan", "ModelVariants", "resolve_model", "compliance_of", "ON_FAILURE"]
