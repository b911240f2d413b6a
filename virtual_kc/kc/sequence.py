"""K&C test sequences: the YAML schema, its validation and its expansion into solver steps.

A test sequence (``test_sequences/*.yaml``) says what a physical K&C rig would do to one wheel:
which loads and displacements it applies, in which order, what it holds meanwhile, and which
gradients it reports. The README section "Test sequences" documents the schema with an annotated
example; :data:`INPUTS` lists the inputs and :mod:`virtual_kc.kc.gradients` the gradients.

Units: sequence inputs are what users think in, with the unit in every name: forces in N
(``Fy_N``), moments in N*m (``Mz_Nm``), rack travel and wheel travel in mm. The conversion of
moments to the config's N*mm happens in one place only, :func:`virtual_kc.kc.runner.load_case`.

Every mistake in a sequence file is a :class:`~virtual_kc.errors.ConfigError` naming the file,
the YAML line, the field path, what was found and what was expected.
"""
from __future__ import annotations

import difflib
import fnmatch
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import ConfigError
from ..model.yamlio import Field, document_line, load_yaml, parse_yaml_text
from .gradients import GradientRequest, parse_request
from .inputs import INPUTS, WHEEL_INPUT_KINDS, InputSpec, did_you_mean as _did_you_mean, input_order as _input_order, input_spec, split_input  # noqa: F401 - re-exported

DEFAULT_MODEL = "double_wishbone.yaml"
MAX_STEPS_PER_SWEEP = 10_000
MAX_STEPS = 100_000  # per run: a typo such as steps: 1e6 must not run for a day


PARAMETER_KINDS = ("bushing_scale", "rod_rate_scale")
LOAD_AT_NAMES = ("contact_patch", "centre")
RESERVED_NAMES = ("step", "label", "phase", "direction", "converged", "iterations", "substeps", "residual_N",
                  "residual_Nmm", "solve_ms", "equilibrium_error", "load_fraction", "message", "load_at")
EXPECT = ("convergence", "non_convergence")

TOP_KEYS = ("name", "description", "model", "applies_to", "requires", "expect", "reports", "parameters", "base",
            "load_at", "phases")

#: What a sequence may require of a model (``requires: {left_right_wheels: true, ...}``), checked
#: against the model's structure, whatever its file is called: name -> what the model must have
REQUIREMENTS = MappingProxyType({
    "left_right_wheels": "one left and one right wheel (an axle of two wheels)",
    "rack": "a steering rack (a bushing connected to the rack)",
    "anti_roll_bar": "an anti-roll bar (anti_roll_bars:)",
})
PHASE_KEYS = ("name", "description", "sweep", "steps", "set", "for_each", "up_down", "hold", "repeat",
              "from_rest", "load_at")
SWEEP_KEYS = ("from", "to", "steps")


# ------------------------------------------------------------------------------------------------
# The parsed sequence
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sweep:
    """One input swept linearly over ``steps`` points from ``start`` to ``stop`` (both included)."""

    input: str
    start: float
    stop: float
    steps: int

    def values(self) -> np.ndarray:
        """The points, rounded to 12 significant digits (0.6, not linspace's 0.6000000000000001)."""
        v = np.linspace(self.start, self.stop, self.steps) if self.steps > 1 else np.array([self.stop])
        return np.array([float(f"{x:.12g}") for x in v])


@dataclass(frozen=True)
class ExplicitStep:
    label: str  # "" = automatic
    inputs: MappingProxyType
    load_at: object  # None = the phase's


@dataclass(frozen=True)
class Phase:
    """One phase of a sequence: a linear sweep or a list of explicit steps, plus modifiers.

    ``for_each`` is an outer loop (cartesian product) over other inputs or parameters, e.g. the
    paper's parameter K; ``repeat`` runs the phase again; ``up_down`` adds the return sweep;
    ``hold`` appends steps at the last value; ``from_rest`` solves every step from the design state.
    """

    name: str
    description: str
    sweeps: tuple  # of Sweep (empty for explicit steps)
    explicit: tuple  # of ExplicitStep (empty for a sweep)
    set: MappingProxyType  # constant inputs of this phase
    for_each: tuple  # of (input or parameter name, tuple of values)
    up_down: bool
    hold: int
    repeat: int
    from_rest: bool
    load_at: object  # "contact_patch" | "centre" | (x, y, z)
    line: int | None = None

    @property
    def swept_inputs(self) -> tuple:
        if self.sweeps:
            return tuple(s.input for s in self.sweeps)
        names = []
        for st in self.explicit:
            for k in st.inputs:
                if k not in names:
                    names.append(k)
        return tuple(names)


@dataclass(frozen=True)
class ParameterSpec:
    """A named model parameter the sequence can sweep like an input.

    ``bushing_scale``: ``model.with_bushing_scale(value, group, part, directions)`` (the paper's K of
    Section 6 is ``{group: chassis, part: nonlinear}``). ``rod_rate_scale``: the axial curve of spring
    rod ``rod`` multiplied by the value (its bump and rebound stops are not scaled); a large value
    makes the rod practically rigid, as the paper's "infinitely stiff" spring of Section 6.
    """

    name: str
    kind: str
    options: MappingProxyType
    default: float = 1.0


@dataclass(frozen=True)
class StepSpec:
    """One step to solve: the full input state and how to start it."""

    index: int
    label: str
    phase: str
    direction: str  # "up", "down", "hold" (sweeps) or "step" (explicit steps)
    inputs: MappingProxyType  # every input of the sequence, plus its parameters
    load_at: object
    from_rest: bool


@dataclass(frozen=True, eq=False)
class Sequence:
    """A validated test sequence. Build it with :func:`load_sequence` or :func:`sequence_from_text`."""

    name: str
    description: str
    file: str
    text: str
    model: str  # as written (default double_wishbone.yaml)
    model_path: str | None  # resolved absolute path, None when the file was not found (see load_model)
    applies_to: tuple
    expect: str
    reports: tuple  # of GradientRequest
    parameters: MappingProxyType  # name -> ParameterSpec
    base: MappingProxyType  # input -> value held throughout
    phases: tuple
    inputs: tuple  # every input the sequence uses, canonical order, then the parameters
    load_points: tuple  # distinct load points used, in order of first use
    displacement_control: bool  # True when wheel_travel_mm is used: the wheel pad is there all run
    model_line: int | None = None
    lines: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))  # field path -> YAML line
    # input -> the field path of its first use in the file (e.g. "phases[1].sweep.rack_mm"), for
    # errors found later against a model
    input_paths: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    requires: tuple = ()  # names of REQUIREMENTS the model must meet (``requires:``)
    # base inputs whose value is ``design`` (the wheel load at design height), until
    # virtual_kc.kc.runner.resolve_design replaces them with the model's numbers (base holds NaN)
    design: tuple = ()
    overrides: tuple = ()  # the --set overrides applied, ((name, value as given), ...)
    design_loads: object = None  # {wheel: N} once ``design`` was resolved against a model
    # a measured test re-run along its own input path (virtual_kc.measurement): its gradients hold
    # no other input fixed (a rig holds them only nearly constant), only the driving input's window
    measured: bool = False

    # -- expansion ----------------------------------------------------------------------------------
    def steps(self) -> list:
        """Every step of the run, in order, as :class:`StepSpec`."""
        if self.design:
            raise ValueError(f"{self.file}: {', '.join(self.design)}: design is a wheel load of a model: resolve it "
                             "with virtual_kc.kc.runner.resolve_design(sequence, model) first")
        out = []
        for ph in self.phases:
            for st in _expand_phase(self, ph, len(out)):
                out.append(st)
        return out

    @property
    def n_steps(self) -> int:
        return len(replace(self, design=()).steps()) if self.design else len(self.steps())

    def base_value(self, name: str) -> float:
        """The value of an input or parameter when the sequence does not set it otherwise."""
        if name in self.base:
            return self.base[name]
        if name in self.parameters:
            return self.parameters[name].default
        return input_spec(name).default

    def thinned(self, max_points: int = 3) -> "Sequence":
        """A shorter copy for smoke tests: every sweep and for_each keeps at most ``max_points``
        points (always both ends, so the peak loads stay), explicit steps are kept, repeats and
        holds are dropped."""
        if max_points < 2:
            raise ValueError("max_points must be at least 2")
        phases = []
        for ph in self.phases:
            sweeps = tuple(replace(s, steps=min(s.steps, max_points)) for s in ph.sweeps)
            fe = tuple((n, _thin(v, max_points)) for n, v in ph.for_each)
            phases.append(replace(ph, sweeps=sweeps, for_each=fe, repeat=1, hold=0))
        return replace(self, phases=tuple(phases))

    # -- model ----------------------------------------------------------------------------------------
    def load_model(self):
        """The model the sequence names (a ConfigError pointing at ``model:`` if it is missing)."""
        from ..model.loading import load_model
        if self.model_path is None:
            raise self._model_missing()
        return load_model(self.model_path)

    def _model_missing(self) -> ConfigError:
        from ..resources import bundled_names
        return ConfigError(self.file, self.model_line, "model", f"the model file {self.model!r}, which does not exist",
                           "a model file path or a bundled model name (" + ", ".join(bundled_names("config")) + ")")

    def missing(self, model) -> tuple:
        """The ``requires:`` entries ``model`` does not meet (their names), in file order."""
        return tuple(r for r in self.requires if not _meets(model, r))

    def applies(self, model) -> bool:
        """True when ``model`` meets the sequence's ``requires:`` and matches its ``applies_to``
        (a sequence tied to named models); every other check is :meth:`check_model`'s."""
        if self.missing(model):
            return False
        if not self.applies_to:
            return True
        names = {Path(model.file).name, Path(model.file).stem, model.name}
        return any(fnmatch.fnmatch(n, pat) for n in names for pat in self.applies_to)

    def check_model(self, model) -> None:
        """Check that this sequence can run on ``model``; a ConfigError says why not."""
        missing = self.missing(model)
        if missing:
            r = missing[0]
            raise ConfigError(self.file, self.lines.get(f"requires.{r}"), f"requires.{r}",
                              f"the model {model.name!r} ({model.file}), which has {_has_text(model, r)}",
                              f"a model with {REQUIREMENTS[r]}")
        if not self.applies(model):
            raise ConfigError(self.file, self.lines.get("applies_to"), "applies_to",
                              f"the model {Path(model.file).name!r} ({model.name})",
                              "a model the sequence applies to: " + ", ".join(self.applies_to))
        if any(self._uses_nonzero("rack_mm")) and not any(b.side_a == "rack" for b in model.bushings):
            raise ConfigError(self.file, self.lines.get("rack_mm"), self.input_paths.get("rack_mm", "rack_mm"),
                              f"rack travel on the model {model.name!r}, which has no rack",
                              "a model with a bushing connected to the rack (a steered wheel)")
        for n in self.inputs:
            pre = split_input(n)[0]
            if pre and not model.wheels_addressed(pre):
                raise ConfigError(self.file, self.lines.get(n), self.input_paths.get(n, n),
                                  f"the wheel prefix {pre!r}, which addresses no wheel of the model {model.name!r}",
                                  "a wheel name (" + ", ".join(w.name for w in model.wheels) + "), left or right")
        for p in self.parameters.values():
            if p.kind == "bushing_scale":
                g = p.options["group"]
                if g != "all" and g not in model.bushing_groups():
                    path = f"parameters.{p.name}.bushing_scale.group"
                    raise ConfigError(self.file, self.lines.get(path), path,
                                      f"the bushing group {g!r}, which the model {model.name!r} does not have",
                                      "one of " + ", ".join(model.bushing_groups() + ["all"])
                                      + _did_you_mean(g, model.bushing_groups() + ["all"]))
            elif p.kind == "rod_rate_scale":
                rods = [s.name for s in model.spring_rods]
                if p.options["rod"] not in rods:
                    path = f"parameters.{p.name}.rod_rate_scale.rod"
                    raise ConfigError(self.file, self.lines.get(path), path,
                                      f"the spring rod {p.options['rod']!r}, which the model {model.name!r} "
                                      "does not have", "one of " + ", ".join(rods) + _did_you_mean(p.options["rod"], rods))
                if not model.source_text:
                    raise ConfigError(self.file, self.lines.get(f"parameters.{p.name}"), f"parameters.{p.name}",
                                      "a model built in code (no YAML source)", "a model loaded from a file")

    def _uses_nonzero(self, name):
        for st in (replace(self, design=()) if self.design else self).steps():  # design: NaN, not name
            yield st.inputs.get(name, 0.0) != 0.0


def _meets(model, requirement: str) -> bool:
    if requirement == "left_right_wheels":
        return model.left_right_wheels is not None
    if requirement == "rack":
        return any(b.side_a == "rack" for b in model.bushings)
    return bool(model.anti_roll_bars)  # anti_roll_bar


def _has_text(model, requirement: str) -> str:
    """What ``model`` has instead of the requirement, for the error."""
    if requirement == "left_right_wheels":
        ws = ", ".join(f"{w.name} ({w.side})" for w in model.wheels)
        return f"{len(model.wheels)} wheel{'s' if len(model.wheels) != 1 else ''}: {ws}"
    if requirement == "rack":
        return "no bushing connected to the rack"
    return "no anti-roll bar"


def _thin(values, n):
    if len(values) <= n:
        return tuple(values)
    idx = np.unique(np.round(np.linspace(0, len(values) - 1, n)).astype(int))
    return tuple(values[i] for i in idx)


# ------------------------------------------------------------------------------------------------
# Expansion into steps
# ------------------------------------------------------------------------------------------------
def _fmt_value(v: float) -> str:
    return f"{v:g}"


def _expand_phase(seq: Sequence, ph: Phase, first_index: int):
    base = {n: seq.base_value(n) for n in seq.inputs}
    base.update(ph.set)
    loops = [()]
    for name, values in ph.for_each:
        loops = [prev + ((name, v),) for prev in loops for v in values]
    idx = first_index
    for combo in loops:
        for rep in range(ph.repeat):
            prefix = ph.name
            if combo:
                prefix += "/" + ",".join(f"{n}={_fmt_value(v)}" for n, v in combo)
            if ph.repeat > 1:
                prefix += f"/rep{rep + 1}"
            state = dict(base)
            state.update(dict(combo))
            seqs = []  # (direction, inputs update, label, load_at)
            if ph.sweeps:
                cols = [s.values() for s in ph.sweeps]
                pts = [{s.input: float(c[j]) for s, c in zip(ph.sweeps, cols)} for j in range(len(cols[0]))]
                seqs += [("up", p, "", None) for p in pts]
                if ph.up_down:
                    seqs += [("down", p, "", None) for p in reversed(pts[:-1])]
            else:
                pts = [(dict(st.inputs), st.label, st.load_at) for st in ph.explicit]
                seqs += [("step", p, lab, la) for p, lab, la in pts]
                if ph.up_down:
                    seqs += [("down", p, "", la) for p, lab, la in reversed(pts[:-1])]
            if ph.hold and seqs:
                last = seqs[-1]
                seqs += [("hold", last[1], "", last[3])] * ph.hold
            counters = {}
            for direction, upd, lab, la in seqs:
                k = counters.get(direction, 0)
                counters[direction] = k + 1
                inputs = dict(state)  # unset inputs: the base state, the phase's set, the for_each values
                inputs.update(upd)
                label = lab if lab else f"{prefix}/{direction}/{k:03d}"
                if lab and (combo or ph.repeat > 1):
                    label = f"{prefix}/{lab}"
                ordered = MappingProxyType({n: float(inputs[n]) for n in seq.inputs})
                yield StepSpec(idx, label, ph.name, direction, ordered, la if la is not None else ph.load_at,
                               ph.from_rest)
                idx += 1


# ------------------------------------------------------------------------------------------------
# Loading and validation
# ------------------------------------------------------------------------------------------------
def load_sequence(path_or_name) -> Sequence:
    """Load and validate a sequence file (a path or a bundled name such as ``lateral``)."""
    from ..resources import resolve_resource
    try:
        p = resolve_resource(str(path_or_name), "test_sequences")
    except FileNotFoundError:
        from ..resources import bundled_names
        raise ConfigError(str(path_or_name), None, "<file>", "no such test sequence",
                          "a sequence file path or a bundled name (" + ", ".join(bundled_names("test_sequences"))
                          + ")") from None
    data, text = load_yaml(p)
    return sequence_from_data(data, str(p), text)


def sequence_from_text(text: str, file: str = "<text>") -> Sequence:
    return sequence_from_data(parse_yaml_text(text, file), file, text)




def _unit_hint(name: str) -> str:
    n = str(name)
    if n.startswith("M") and (n.endswith("_Nmm") or n.endswith("_N")):
        return "; moments are in N*m in sequences (Mz_Nm)"
    if n.endswith("_kN") or n.endswith("_m"):
        return "; sequences use N, N*m and mm"
    return ""


def input_value(fld: Field, name: str, params) -> float:
    if name in params:
        v = fld.number(f"a positive factor for the parameter {name}", positive=True, max_abs=1e6)
        return v
    spec = input_spec(name)
    if spec.kind == "preload":
        return fld.number("a preload factor between 0 and 10 (1 = as designed)", nonnegative=True, max_abs=spec.max_abs)
    unit = {"force": "N", "moment": "N*m", "rack": "mm", "travel": "mm"}[spec.kind]
    return fld.number(f"a finite number in {unit} (|value| <= {spec.max_abs:g})", max_abs=spec.max_abs)


def _check_input_name(fld: Field, key, params, what="an input") -> str:
    name = str(key)
    allowed = list(INPUTS) + list(params)
    if input_spec(name) is not None and name not in params:
        return name
    if "." in name and INPUTS.get(split_input(name)[1]) is not None:
        pre, base = split_input(name)
        raise ConfigError(fld.file, fld.line, fld.path, f"the input {name!r}",
                          f"{what}: a wheel prefix (a wheel name, left or right) only on the wheel inputs "
                          + ", ".join(n for n, sp in INPUTS.items() if sp.kind in WHEEL_INPUT_KINDS)
                          + (f" ({base} acts on the whole model)" if pre.isidentifier() else ""))
    if name not in allowed:
        raise ConfigError(fld.file, fld.line, fld.path, f"the unknown input {name!r}",
                          f"{what}: one of {', '.join(allowed)}{_did_you_mean(name, allowed)}{_unit_hint(name)}")
    return name


def _input_mapping(fld: Field, params, what="a mapping of inputs to values") -> dict:
    fld.mapping(what)
    out = {}
    for k, v in fld.items():
        name = _check_input_name(v, k, params)
        out[name] = input_value(v, name, params)
    return out


def _load_at(fld: Field):
    v = fld.value
    if isinstance(v, str):
        return fld.text("contact_patch, centre or [x, y, z] in mm", choices=LOAD_AT_NAMES)
    if isinstance(v, list):
        return tuple(fld.vector(3, "contact_patch, centre or a point [x, y, z] in mm on the wheel carrier",
                                max_abs=1e4))
    raise fld.error(_found(v), "contact_patch, centre or [x, y, z] in mm")


def _found(v):
    from ..model.yamlio import type_name
    return type_name(v)


def _steps_count(fld: Field, what) -> int:
    v = fld.value
    if isinstance(v, bool) or not isinstance(v, int):
        raise fld.error(_found(v), f"a whole number of {what} (>= 1)")
    if v < 1:
        raise fld.error(f"the step count {v}", f"a whole number of {what} (>= 1)")
    if v > MAX_STEPS_PER_SWEEP:
        raise fld.error(f"the step count {v}", f"at most {MAX_STEPS_PER_SWEEP} {what}")
    return int(v)


def _values_spec(fld: Field, name, params) -> tuple:
    """``[v1, v2, ...]`` or ``{from, to, steps}``: values of a for_each loop."""
    if isinstance(fld.value, list):
        items = fld.list("a non-empty list of values or {from, to, steps}", min_len=1)
        return tuple(input_value(it, name, params) for it in items)
    sw = _sweep(fld, name, params)
    return tuple(float(x) for x in sw.values())


def _sweep(fld: Field, name, params) -> Sweep:
    fld.mapping("{from: value, to: value, steps: number of points}")
    fld.check_keys(SWEEP_KEYS, SWEEP_KEYS)
    a = input_value(fld.get("from"), name, params)
    b = input_value(fld.get("to"), name, params)
    n = _steps_count(fld.get("steps"), "points (both ends included)")
    if n == 1 and a != b:
        raise fld.get("steps").error("1 point for a sweep from %g to %g" % (a, b),
                                     "at least 2 points (both ends are solved), or from equal to to")
    return Sweep(name, a, b, n)


def sequence_from_data(data, file: str, text: str = "") -> Sequence:
    root = Field(data, file, document_line(data, text), "")
    root.mapping("a mapping with the fields " + ", ".join(TOP_KEYS))
    root.check_keys(TOP_KEYS, ("name", "phases"))
    name = root.get("name").text("a sequence name")
    description = root.get("description", "").value or ""
    if not isinstance(description, str):
        raise root.get("description").error(_found(description), "a text")

    # model
    model_f = root.get("model", DEFAULT_MODEL)
    model = model_f.text("a model file path or a bundled model name")
    model_path = _resolve_model(model, file)
    model_line = model_f.line if root.has("model") else None
    if model_path is None and root.has("model"):
        from ..resources import bundled_names
        raise model_f.error(f"the model file {model!r}, which does not exist",
                            "a model file path or a bundled model name (" + ", ".join(bundled_names("config")) + ")")

    applies_to = ()
    if root.has("applies_to"):
        af = root.get("applies_to")
        applies_to = tuple(it.text("a model file name or pattern, e.g. double_wishbone*.yaml")
                           for it in af.list("a list of model file names or patterns", min_len=1))
    requires = ()
    if root.has("requires"):
        rq = root.get("requires").mapping("a mapping of requirements to true, e.g. {left_right_wheels: true} ("
                                         + ", ".join(REQUIREMENTS) + ")")
        names = []
        for k, v in rq.items():
            k = str(k)
            if k not in REQUIREMENTS:
                raise v.error(f"the unknown requirement {k!r}",
                              "one of " + ", ".join(REQUIREMENTS) + _did_you_mean(k, REQUIREMENTS))
            if v.boolean("true (the model must have it) or false (it need not)"):
                names.append(k)
        requires = tuple(names)
    expect = root.get("expect", "convergence").text("convergence or non_convergence", choices=EXPECT)

    # parameters
    params = {}
    if root.has("parameters"):
        for pn, pf in root.get("parameters").mapping("a mapping of parameter names").items():
            pn = str(pn)
            if pn in INPUTS or pn in RESERVED_NAMES or not pn.isidentifier():
                raise pf.error(f"the parameter name {pn!r}",
                               "an identifier that is not an input or a column name (e.g. K)")
            params[pn] = _parameter(pf, pn)

    # base state
    base = {}
    design = ()
    if root.has("base"):
        bf = root.get("base").mapping("a mapping of inputs held throughout, e.g. {Fz_N: 4709} or {Fz_N: design}")
        for k, v in bf.items():
            n = _check_input_name(v, k, params)
            if n == "Fz_N" and v.value == "design":
                # the wheel load at design height: a number once the model is known (kc/trim.py)
                design = ("Fz_N",)
                base[n] = math.nan
            elif n == "Fz_N" and isinstance(v.value, str):
                raise v.error(f"the text {v.value!r}", "a finite number in N, or design (the wheel load the "
                              "spring preloads hold at zero wheel travel)" + _did_you_mean(v.value, ["design"]))
            else:
                base[n] = input_value(v, n, params)
    default_load_at = _load_at(root.get("load_at")) if root.has("load_at") else "contact_patch"

    # phases
    phases = []
    names_seen = {}
    for pf in root.get("phases").list("a non-empty list of phases", min_len=1):
        ph = _phase(pf, params, default_load_at)
        if ph.name in names_seen:
            raise pf.get("name").error(f"the phase name {ph.name!r} a second time", "a unique name per phase")
        names_seen[ph.name] = True
        phases.append(ph)

    # which inputs are used
    used = set(base)
    for ph in phases:
        used.update(ph.set)
        used.update(n for n, _ in ph.for_each)
        used.update(s.input for s in ph.sweeps)
        for st in ph.explicit:
            used.update(st.inputs)
    inputs = _input_order(used) + tuple(params)
    load_points = []
    for ph in phases:
        for la in [ph.load_at] + [st.load_at for st in ph.explicit if st.load_at is not None]:
            if la not in load_points:
                load_points.append(la)
    if any(input_spec(n).at == "centre" for n in used if n not in params) and "centre" not in load_points:
        load_points.append("centre")

    lines, input_paths = _field_lines(root)
    seq = Sequence(name=name, description=description.strip(), file=file, text=text, model=model,
                   model_path=model_path, applies_to=applies_to, requires=requires, design=design,
                   expect=expect, reports=(),
                   parameters=MappingProxyType(params), base=MappingProxyType(base), phases=tuple(phases),
                   inputs=inputs, load_points=tuple(load_points),
                   displacement_control=any(split_input(n)[1] == "wheel_travel_mm" for n in used),
                   model_line=model_line,
                   lines=MappingProxyType(lines), input_paths=MappingProxyType(input_paths))
    total = 0
    for ph in phases:
        total += _phase_len(ph)
    if total > MAX_STEPS:
        raise root.get("phases").error(f"{total} steps in all", f"at most {MAX_STEPS} steps per run")

    # reports (needs the phases: a gradient must be driven by a swept input)
    reports = []
    if root.has("reports"):
        keys = {}
        for rf in root.get("reports").list("a list of gradient names or {name, window, input, by}"):
            req = parse_request(rf, seq)
            if req.key in keys:
                raise rf.error(f"the gradient {req.key!r} a second time",
                               "each gradient once (give `input:` to report it for another input)")
            keys[req.key] = True
            reports.append(req)
    return replace(seq, reports=tuple(reports))


def _field_lines(root: Field) -> tuple[dict, dict]:
    """Lines for errors found later against a model: applies_to, parameter options, and the
    first place (in file order) each input is used; and that place's field path per input."""
    lines = {}
    if root.has("applies_to"):
        lines["applies_to"] = root.get("applies_to").line
    if root.has("requires") and isinstance(root.get("requires").value, dict):
        for k, v in root.get("requires").items():
            lines[f"requires.{k}"] = v.line
    if root.has("parameters"):
        for pn, pf in root.get("parameters").items():
            lines[f"parameters.{pn}"] = pf.line
            for kind, kf in pf.items():
                if isinstance(kf.value, dict):
                    for opt, of in kf.items():
                        lines[f"parameters.{pn}.{kind}.{opt}"] = of.line
    first = []

    def note(fld: Field):
        if isinstance(fld.value, dict):
            for k, v in fld.items():
                if input_spec(str(k)) is not None:
                    first.append((v.line or 0, k, v.path))
    if root.has("base"):
        note(root.get("base"))
    for pf in root.get("phases").list():
        for key in ("set", "for_each", "sweep"):
            if pf.has(key):
                note(pf.get(key))
        if pf.has("steps"):
            for sf in pf.get("steps").list():
                note(sf)
    paths = {}
    for line, k, path in sorted(first):
        lines.setdefault(k, line)
        paths.setdefault(k, path)
    return lines, paths


def _phase_len(ph: Phase) -> int:
    n = ph.sweeps[0].steps if ph.sweeps else len(ph.explicit)
    if ph.up_down:
        n += n - 1
    n += ph.hold
    n *= ph.repeat
    for _, v in ph.for_each:
        n *= len(v)
    return n


def _resolve_model(model: str, seq_file: str) -> str | None:
    from ..resources import resolve_resource
    m = Path(model).expanduser()
    if not m.is_absolute() and seq_file and not seq_file.startswith("<"):
        # a relative path (a bare file name too): relative to the sequence file first, as an
        # axle's corner files and a study's model are; then the working directory and the bundled files
        cand = Path(seq_file).parent / m
        for c in (cand, cand.with_name(cand.name + ".yaml")):
            if c.is_file():
                return str(c.absolute())
    try:
        return str(resolve_resource(model, "config"))
    except (FileNotFoundError, ValueError):
        return None


def _parameter(pf: Field, name: str) -> ParameterSpec:
    pf.mapping("a mapping with one parameter kind (" + ", ".join(PARAMETER_KINDS) + ") and optionally default")
    pf.check_keys(PARAMETER_KINDS + ("default", "description"))
    kinds = [k for k in PARAMETER_KINDS if pf.has(k)]
    if len(kinds) != 1:
        raise pf.error(f"{len(kinds)} parameter kinds", "exactly one of " + ", ".join(PARAMETER_KINDS))
    kind = kinds[0]
    of = pf.get(kind)
    of.mapping("a mapping of options")
    if kind == "bushing_scale":
        of.check_keys(("group", "part", "directions"), ("group",))
        opts = {"group": of.get("group").text("a bushing group name (chassis, wheel, ... or all)"),
                "part": of.get("part", "all").text("all or nonlinear", choices=("all", "nonlinear"))}
        dirs = ("x", "y", "z", "rx", "ry", "rz")
        if of.has("directions"):
            opts["directions"] = tuple(it.text("a direction", choices=dirs)
                                       for it in of.get("directions").list("a list of directions", min_len=1))
        else:
            opts["directions"] = dirs
    else:
        of.check_keys(("rod",), ("rod",))
        opts = {"rod": of.get("rod").text("a spring rod name of the model")}
    default = pf.get("default", 1.0).number("a positive factor", positive=True, max_abs=1e6)
    return ParameterSpec(name, kind, MappingProxyType(opts), default)


def _phase(pf: Field, params, default_load_at) -> Phase:
    pf.mapping("a phase: a mapping with name and either sweep or steps")
    pf.check_keys(PHASE_KEYS, ("name",))
    name = pf.get("name").text("a phase name")
    if "/" in name:
        raise pf.get("name").error(f"the phase name {name!r}", "a name without '/' (labels use it as a separator)")
    if pf.has("sweep") == pf.has("steps"):
        raise pf.error("both sweep and steps" if pf.has("sweep") else "neither sweep nor steps",
                       "exactly one of sweep (linear) or steps (explicit list)")
    load_at = _load_at(pf.get("load_at")) if pf.has("load_at") else default_load_at
    sweeps, explicit = (), ()
    if pf.has("sweep"):
        sf = pf.get("sweep").mapping("a mapping of inputs to {from, to, steps}")
        items = list(sf.items())
        if not items:
            raise sf.error("an empty mapping", "at least one input to sweep")
        sw = []
        for k, v in items:
            n = _check_input_name(v, k, params, "a swept input")
            sw.append(_sweep(v, n, params))
        counts = {s.steps for s in sw}
        if len(counts) > 1:
            raise sf.error("inputs swept with different step counts " + ", ".join(f"{s.input}: {s.steps}" for s in sw),
                           "the same steps for every input swept together (they move in lockstep)")
        sweeps = tuple(sw)
    else:
        ex = []
        for sf in pf.get("steps").list("a non-empty list of steps, each a mapping of inputs", min_len=1):
            sf.mapping("a step: a mapping of inputs (and optionally label, load_at)")
            lab = ""
            la = None
            vals = {}
            for k, v in sf.items():
                if k == "label":
                    lab = v.text("a step label")
                elif k == "load_at":
                    la = _load_at(v)
                else:
                    n = _check_input_name(v, k, params)
                    vals[n] = input_value(v, n, params)
            ex.append(ExplicitStep(lab, MappingProxyType(vals), la))
        explicit = tuple(ex)
    setv = _input_mapping(pf.get("set"), params, "a mapping of inputs held in this phase") if pf.has("set") else {}
    fe = []
    if pf.has("for_each"):
        ff = pf.get("for_each").mapping("a mapping of inputs or parameters to value lists or {from, to, steps}")
        for k, v in ff.items():
            n = _check_input_name(v, k, params, "a for_each input or parameter")
            vals = _values_spec(v, n, params)
            if len(set(vals)) != len(vals):
                raise v.error(f"the value {next(x for x in vals if vals.count(x) > 1)!r} twice",
                              "distinct values (each for_each value runs the phase once; use repeat)")
            fe.append((n, vals))
    # an input may be given in one place per phase only
    seen = {}
    for where, names in (("set", list(setv)), ("for_each", [n for n, _ in fe]),
                         ("sweep", [s.input for s in sweeps])):
        for n in names:
            if n in seen:
                raise pf.get(where).error(f"the input {n!r} in both {seen[n]} and {where}",
                                          "each input in one of set, for_each, sweep")
            seen[n] = where
    fe_names = [n for n, _ in fe]
    for st, sf in zip(explicit, pf.get("steps").list() if explicit else []):
        for n in st.inputs:
            if n in fe_names:
                raise sf.error(f"the input {n!r} in both for_each and a step", "each input in one of for_each, steps")
    up_down = pf.get("up_down", False).boolean("true or false (add the return sweep)")
    hold = pf.get("hold", 0).integer("a whole number of hold steps (>= 0)", minimum=0)
    if hold > MAX_STEPS_PER_SWEEP:
        raise pf.get("hold").error(f"the number {hold}", f"at most {MAX_STEPS_PER_SWEEP} hold steps")
    repeat = _steps_count(pf.get("repeat"), "repeats") if pf.has("repeat") else 1
    from_rest = pf.get("from_rest", False).boolean("true or false (solve every step from the design state)")
    desc = pf.get("description", "").value or ""
    return Phase(name, str(desc).strip(), sweeps, explicit, MappingProxyType(setv), tuple(fe), up_down, hold, repeat,
                 from_rest, load_at, pf.line)


__all__ = ["REQUIREMENTS", "INPUTS", "InputSpec", "input_spec", "split_input", "WHEEL_INPUT_KINDS", "Sequence", "Phase", "Sweep", "ExplicitStep", "ParameterSpec", "GradientRequest",
           "StepSpec", "load_sequence", "sequence_from_text", "sequence_from_data", "DEFAULT_MODEL"]
