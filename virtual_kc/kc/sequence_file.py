"""Reading a test sequence file: the YAML schema of docs/sequences.md validated into a :class:`~virtual_kc.kc.sequence.Sequence`, every mistake a ConfigError naming the file, the line, the field, what was found and what was expected."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType
from ..errors import ConfigError
from ..model.yamlio import Field, document_line, load_yaml, parse_yaml_text
from .gradients import parse_request
from .inputs import INPUTS, WHEEL_INPUT_KINDS, did_you_mean as _did_you_mean, input_order as _input_order, input_spec, split_input
from .sequence import (DEFAULT_MODEL, EXPECT, LOAD_AT_NAMES, MAX_STEPS, MAX_STEPS_PER_SWEEP, PARAMETER_KINDS, PHASE_KEYS,
                       REQUIREMENTS, RESERVED_NAMES, SWEEP_KEYS, TOP_KEYS, ExplicitStep, ParameterSpec, Phase, Sequence,
                       Sweep, phase_len)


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
    unit = {"force": "N", "moment": "N*m", "rack": "mm", "steer": "deg", "steer_torque": "N*m", "travel": "mm"}[spec.kind]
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
        total += phase_len(ph)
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


__all__ = ["load_sequence", "sequence_from_text", "sequence_from_data", "input_value"]
