"""The study file: base model, what each variant evaluates, the factors and the design.

A study file is YAML (see ``docs/studies.md``); :func:`load_study` reads it once, validates it
against the model and its sequences and returns a :class:`Study`. Every mistake is one
:class:`~virtual_kc.errors.ConfigError` naming the file, the line, the field path, what was found
and what was expected, as for models and sequences.

A study travels to the workers of a cluster as a :class:`StudySource` (the texts of the study
file, the model file and the sequence files, plain strings): a worker rebuilds the same
:class:`Study` from it once, without needing the files on its own disk.

Units: hardpoint offsets in mm (vehicle frame, X forward, Y left, Z up), rate factors are
dimensionless scales of the characteristic (1 = the model's own), preload offsets in N.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..model.yamlio import Field, document_line, parse_yaml_text

TOP_KEYS = ("name", "description", "model", "evaluate", "factors", "design", "chunk_size")
DESIGNS = ("monte_carlo", "latin_hypercube", "sobol", "saltelli", "full_factorial", "one_at_a_time")
FACTOR_KINDS = ("hardpoint", "hardpoints", "bushing_rate", "spring_rate", "trackrod_rate", "spring_preload",
                "anti_roll_bar_rate", "friction")
AXES = ("x", "y", "z")
MAX_VARIANTS = 10_000_000
MAX_CHUNK = 100_000


@dataclass(frozen=True)
class Factor:
    """One design factor: a column of the design, ``low``..``high`` around ``nominal``.

    ``kind``: ``hardpoint`` (``target`` = (point, axis index); value = offset in mm),
    ``bushing_rate`` (``target`` = bushing names; value = scale of their curves in ``directions``,
    ``part`` all | nonlinear), ``rod_rate`` (``target`` = (rod,); value = scale of its axial
    characteristic, stops excluded), ``rod_preload`` (``target`` = (rod,); value = preload
    offset in N), ``bar_rate`` (``target`` = (anti-roll bar,); value = scale of its torsional
    characteristic) or ``friction_scale`` (``target`` = bushing and spring rod names; value = scale
    of their friction elements' limits, the pre-slip rates kept; docs/hysteresis.md). On an axle the targets carry the corners' suffixes (``spring_L``).
    ``levels``: explicit values for full-factorial and one-at-a-time designs.
    """

    name: str
    kind: str
    target: tuple
    nominal: float
    low: float
    high: float
    levels: tuple = ()
    directions: tuple = ("x", "y", "z", "rx", "ry", "rz")
    part: str = "all"
    line: int | None = None


@dataclass(frozen=True)
class Response:
    """A response column: a gradient the sequence reports (``gradient`` = its key) or a channel
    (``channel``) at the step labelled ``step``."""

    name: str
    evaluation: int
    gradient: str | None = None
    channel: str | None = None
    step: str | None = None
    unit: str = ""


@dataclass(frozen=True)
class Evaluation:
    """One sequence every variant runs, and the responses kept from it."""

    sequence: object  # virtual_kc.kc.sequence.Sequence
    responses: tuple


@dataclass(frozen=True)
class Design:
    kind: str
    samples: int = 0
    seed: int | None = None
    distribution: str = "uniform"  # monte_carlo: uniform | normal
    sigmas: float = 3.0  # monte_carlo normal: the half range is this many standard deviations
    levels: int = 2
    scramble: bool = True


@dataclass(frozen=True)
class StudySource:
    """Everything needed to rebuild a :class:`Study` anywhere: plain texts, picklable."""

    text: str
    file: str
    sources: tuple  # ((kind, name as written, resolved file, text), ...)
    overrides: tuple = ()  # the --set pairs (name, value text), applied to every sequence that has the name

    @property
    def digest(self) -> str:
        h = hashlib.sha256()
        for part in (self.text, self.file) + tuple(x for s in self.sources for x in s) + tuple(
                f"--set {n}={v}" for n, v in self.overrides):
            h.update(part.encode("utf-8"))
            h.update(b"\0")
        return h.hexdigest()


@dataclass(frozen=True, eq=False)
class Study:
    name: str
    description: str
    file: str
    model: object  # SuspensionModel
    evaluations: tuple
    factors: tuple
    design: Design
    chunk_size: int | None
    source: StudySource
    rod_parts: dict = field(default_factory=dict)  # rod -> (axial without stops, stop curves)

    @property
    def responses(self) -> tuple:
        return tuple(r for e in self.evaluations for r in e.responses)


# ------------------------------------------------------------------------------------------------
def load_study(path, overrides=()) -> Study:
    """Load and validate a study file (a path, or a bundled name such as ``hardpoint_tolerance``)."""
    from ..resources import bundled_names, resolve_resource
    try:
        p = resolve_resource(str(path), "studies")
    except FileNotFoundError:
        raise ConfigError(str(path), None, "<file>", "no such study file",
                          "a study file path or a bundled study name (" + ", ".join(bundled_names("studies"))
                          + ")") from None
    text = p.read_text(encoding="utf-8")
    return study_from_text(text, str(p), overrides=overrides)


def study_from_text(text: str, file: str = "<text>", sources=None, overrides=()) -> Study:
    """Parse a study. ``sources``: the texts of its model and sequence files (a worker passes
    :attr:`StudySource.sources`); None reads them from disk. ``overrides``: ``--set`` pairs
    (:mod:`virtual_kc.kc.trim`), applied to every sequence of the study that has the name (each
    name must be in one at least); ``design`` is the nominal model's wheel load at design height,
    held for every variant."""
    overrides = tuple(overrides or ())
    data = parse_yaml_text(text, file)
    given = {(k, n): (f, t) for k, n, f, t in sources} if sources is not None else None
    used = []

    def fetch(kind, name, fld):
        if given is not None:
            if (kind, name) not in given:
                raise fld.error(f"the {kind} {name!r}, which the study source does not carry", "the same study")
            f, t = given[(kind, name)]
        else:
            from ..resources import bundled_names, resolve_resource
            folder = "config" if kind == "model" else "test_sequences"
            try:
                p = resolve_resource(_relative(name, file), folder)
            except (FileNotFoundError, ValueError):
                raise fld.error(f"the {kind} file {name!r}, which does not exist",
                                f"a {kind} file path or a bundled name ("
                                + ", ".join(bundled_names(folder)) + ")") from None
            f, t = str(p), p.read_text(encoding="utf-8")
        used.append((kind, name, f, t))
        return f, t

    root = Field(data, file, document_line(data, text), "")
    root.mapping("a mapping with the fields " + ", ".join(TOP_KEYS))
    root.check_keys(TOP_KEYS, ("name", "model", "evaluate", "factors", "design"))
    name = root.get("name").text("a study name")
    if not all(c.isalnum() or c in "-_." for c in name):
        raise root.get("name").error(f"the name {name!r}", "letters, digits, - _ . only (it names the run folder)")
    description = root.get("description", "").value or ""
    if not isinstance(description, str):
        raise root.get("description").error(type(description).__name__, "a description text")

    from ..model.loading import model_from_text
    mf = root.get("model")
    mname = mf.text("a model file path or a bundled model name")
    mfile, mtext = fetch("model", mname, mf)
    if given is not None:  # an axle's corner files travel with the study (a worker has no files)
        corners = {n: t for (k, n), (_, t) in given.items() if k == "corner"}
        model = model_from_text(mtext, mfile, corners or None)
        used.extend((k, n, f, t) for (k, n), (f, t) in given.items() if k == "corner")
    else:
        model = model_from_text(mtext, mfile)
        seen = set()
        for c in model.corner_sources:  # as read, under the name the axle file gives them
            if c.file_value not in seen:
                seen.add(c.file_value)
                used.append(("corner", c.file_value, c.path, c.text))

    evaluations = _evaluations(root.get("evaluate"), model, fetch, file, text, overrides)
    rod_parts = _rod_parts(model)
    factors = _factors(root.get("factors"), model, rod_parts)
    names = {}
    for f in factors:
        if f.name in names:
            raise ConfigError(file, f.line, "factors", f"the factor name {f.name!r} twice",
                              "a unique name per factor (give `name:`)")
        names[f.name] = True
    resp_names = set()
    for r in (r for e in evaluations for r in e.responses):
        if r.name in resp_names or r.name in names:
            raise root.get("evaluate").error(f"the response name {r.name!r} twice (or also a factor name)",
                                             "unique response names (give `name:`)")
        resp_names.add(r.name)
    design = _design(root.get("design"), factors)
    chunk = None
    if root.has("chunk_size"):
        chunk = root.get("chunk_size").integer("a whole number of variants per task, 1 or more", minimum=1)
        if chunk > MAX_CHUNK:
            raise root.get("chunk_size").error(f"the number {chunk}", f"at most {MAX_CHUNK} variants per task")
    src = StudySource(text, file, tuple(used), overrides)
    return Study(name, description.strip(), file, model, evaluations, factors, design, chunk, src, rod_parts)


def study_from_source(src: StudySource) -> Study:
    return study_from_text(src.text, src.file, src.sources, src.overrides)


def _relative(name: str, study_file: str) -> str:
    """A relative path is relative to the study file that names it, when that file exists there
    (with or without ``.yaml``); otherwise it is looked up as before: the working directory, then
    the bundled files."""
    p = Path(name).expanduser()
    if not p.is_absolute() and study_file and not study_file.startswith("<"):
        cand = Path(study_file).parent / p
        if cand.is_file() or cand.with_name(cand.name + ".yaml").is_file():
            return str(cand)
    return name


# ------------------------------------------------------------------------------------------------
# evaluate
# ------------------------------------------------------------------------------------------------
def _evaluations(ef: Field, model, fetch, file, text, overrides=()) -> tuple:
    from ..kc.sequence_file import sequence_from_data, sequence_from_text
    from ..kc.runner import resolve_design
    from ..kc.trim import apply_overrides, settable
    items = ef.list("a non-empty list of {sequence, responses}", min_len=1)
    out = []
    applied = set()
    for i, it in enumerate(items):
        it.mapping("a mapping {sequence, responses}")
        it.check_keys(("sequence", "responses"), ("sequence", "responses"))
        sf = it.get("sequence")
        if isinstance(sf.value, dict):
            try:
                seq = sequence_from_data(sf.value, file, text)
            except ConfigError as e:  # the inline sequence's field paths, under this entry
                raise ConfigError(e.file, e.line, f"{sf.path}.{e.field}" if e.field != "<top level>" else sf.path,
                                  e.found, e.expected) from None
        else:
            sname = sf.text("a sequence file path, a bundled sequence name, or an inline sequence mapping")
            sfile, stext = fetch("sequence", sname, sf)
            seq = sequence_from_text(stext, sfile)
        try:
            seq.check_model(model)
        except ConfigError as e:
            raise sf.error(f"a sequence that cannot run on the model ({e.found})", e.expected) from None
        if overrides:  # --set: on this sequence, the names it has
            names = settable(seq)
            mine = tuple((n, v) for n, v in overrides if n in names)
            applied.update(n for n, _ in mine)
            seq = apply_overrides(seq, mine)
        seq = resolve_design(seq, model)  # Fz_N: design -> the nominal model's load at design height
        for p in seq.parameters.values():
            if p.kind == "rod_rate_scale" and p.options["rod"] not in [s.name for s in model.spring_rods]:
                raise sf.error(f"the sequence parameter {p.name!r} on a rod the model does not have",
                               "a sequence for this model")
        responses = []
        labels = [s.label for s in seq.steps()]
        for rf in it.get("responses").list("a non-empty list of gradient names or {channel, step}", min_len=1):
            responses.extend(_response(rf, seq, labels, model, i))
        out.append(_Eval(seq, tuple(responses)))
    for n, _ in overrides:
        if n not in applied:
            from ..kc.inputs import did_you_mean as _did_you_mean
            names = list(dict.fromkeys(x for e in out for x in settable(e.seq)))
            raise ConfigError(file, None, f"--set {n}", f"the name {n!r}, which no sequence of the study has",
                              "one of " + ", ".join(names) + _did_you_mean(n, names))
    return tuple(Evaluation(e.seq, e.responses) for e in out)


@dataclass
class _Eval:
    seq: object
    responses: tuple


def geometry_names(model) -> set:
    """The channels of ``model`` that are geometry metrics (they cost an exact Jacobian per step):
    each wheel's (with its prefix on an axle), an axle's roll centre and each bar's motion ratio."""
    from ..analysis.metrics import nan_metrics
    base = list(nan_metrics(model))
    if not model.is_axle:
        return set(base)
    out = {model.channel_prefix(w) + k for w in model.wheels for k in base}
    out.update(f"{model.channel_prefix(w)}{b.name}.motion_ratio_deg_per_mm" for w in model.wheels
               for b in model.anti_roll_bars)
    if model.left_right_wheels is not None:
        out.update(("axle_roll_centre_height_mm", "axle_roll_centre_y_mm"))
    return out


def _channel_names(model, seq) -> list:
    """Every channel a step of ``seq`` on ``model`` reports, as ``SolveResult.channels`` names them."""
    from ..kc.rows import WHEEL_COLUMNS
    from ..solver.result import Equilibrium
    if not model.is_axle:
        names = list(WHEEL_COLUMNS)
        for s in model.spring_rods:
            names += [f"{s.name}.force_N", f"{s.name}.deformation_mm"]
        if seq.displacement_control:
            names.append("pad_force_N")
        names.append("rack_force_N")
    else:
        names = [model.channel_prefix(w) + c for w in model.wheels for c in WHEEL_COLUMNS]
        for s in model.spring_rods:
            names += [f"{s.name}.force_N", f"{s.name}.deformation_mm"]
        if seq.displacement_control:  # on an axle every wheel stands on a pad then
            names += [model.channel_prefix(w) + "pad_force_N" for w in model.wheels]
        names.append("rack_force_N")
        if model.left_right_wheels is not None:
            names.append("roll_angle_deg")
            if seq.displacement_control:
                names.append("roll_moment_Nm")
        for b in model.anti_roll_bars:
            names += [f"{b.name}.twist_deg", f"{b.name}.torque_Nm"]
        names += Equilibrium.steering_channel_names(model)  # a steering system's (docs/steering.md)
    return names + sorted(geometry_names(model))


def gradient_specs(seq, model) -> dict:
    """``{key: (request, resolved gradient)}`` of every gradient ``seq`` reports on ``model``, as
    ``virtual-kc run`` resolves them (:func:`virtual_kc.kc.gradients.resolve_all`): one per
    report on a single corner, one per wheel (``front_left.bump_steer_deg_per_m``), per bar
    (``front_bar.bar_roll_stiffness_Nm_per_deg``) or for the axle on an axle."""
    from ..kc.gradients import resolve_all
    out = {}
    for req in seq.reports:
        for g in resolve_all(req, seq, model):
            out[g["key"]] = (req, g)
    return out


def _response(rf: Field, seq, labels, model, i) -> list:
    import difflib
    if isinstance(rf.value, str):
        g = rf.text()
        from ..kc.gradients import CATALOGUE
        specs = gradient_specs(seq, model)
        exact = [(k, q) for k, (q, _) in specs.items() if k == g]
        for req in [q for _, q in exact] or seq.reports:  # the first report the name means, as on a corner
            hits = []
            for key, (q, _) in specs.items():
                if q is not req:
                    continue
                prefix = key[:-len(req.key)] if key.endswith(req.key) else ""
                # the key or the name, with its wheel's or bar's prefix; bare on an axle: every wheel's
                if g in (key, prefix + req.name, req.key, req.name):
                    hits.append(key)
            if not hits:
                continue
            if req.by:
                raise rf.error(f"the gradient {g!r}, which the sequence groups by {', '.join(req.by)}",
                               "a gradient without `by:` (a study varies parameters as factors)")
            return [Response(key, i, gradient=key, unit=CATALOGUE[req.name].unit) for key in hits]
        keys = list(specs)
        names = keys + [r.name for r in seq.reports] + [k[:-len(q.key)] + q.name for k, (q, _) in specs.items()
                                                        if k.endswith(q.key)]
        hint = difflib.get_close_matches(g, names, n=1, cutoff=0.5)
        raise rf.error(f"the gradient {g!r}, which the sequence {seq.name!r} does not report"
                       + (f" on the model {model.name!r}" if model.is_axle else ""),
                       "one of its reports: " + (", ".join(keys) or "(none)")
                       + (f" (did you mean {hint[0]!r}?)" if hint else ""))
    rf.mapping("a gradient name or a mapping {channel, step, name}")
    rf.check_keys(("channel", "step", "name"), ("channel", "step"))
    ch = rf.get("channel").text("a channel name")
    chans = _channel_names(model, seq)
    if ch not in chans:
        hint = difflib.get_close_matches(ch, chans, n=1)
        raise rf.get("channel").error(f"the unknown channel {ch!r}", "one of " + ", ".join(chans)
                                      + (f" (did you mean {hint[0]!r}?)" if hint else ""))
    st = rf.get("step").text("a step label of the sequence")
    if st not in labels:
        hint = difflib.get_close_matches(st, labels, n=1)
        shown = ", ".join(labels[:8]) + (" ..." if len(labels) > 8 else "")
        raise rf.get("step").error(f"the step label {st!r}, which the sequence does not have",
                                   f"one of {shown}" + (f" (did you mean {hint[0]!r}?)" if hint else ""))
    if labels.count(st) > 1:
        raise rf.get("step").error(f"the step label {st!r}, which {labels.count(st)} steps share",
                                   "a label that names one step")
    default = f"{ch}@{st}"
    name = rf.get("name", default).text("a response name")
    unit = ch.rsplit("_", 1)[-1] if "_" in ch else ""
    return [Response(name, i, channel=ch, step=st, unit=unit)]


# ------------------------------------------------------------------------------------------------
# factors
# ------------------------------------------------------------------------------------------------
def _rod_parts(model) -> dict:
    from ..model.sources import rod_parts
    return rod_parts(model)


def _factors(ff: Field, model, rod_parts) -> tuple:
    out = []
    for it in ff.list("a non-empty list of factors", min_len=1):
        it.mapping("a factor mapping with one of " + ", ".join(FACTOR_KINDS))
        kinds = [k for k in FACTOR_KINDS if it.has(k)]
        if len(kinds) != 1:
            import difflib
            unknown = [k for k in it.value if k not in FACTOR_KINDS]
            hint = difflib.get_close_matches(str(unknown[0]), FACTOR_KINDS, n=1) if unknown else []
            raise it.error(f"{len(kinds)} factor kinds" + (f" (and the field {unknown[0]!r})" if unknown else ""),
                           "exactly one of " + ", ".join(FACTOR_KINDS)
                           + (f" (did you mean {hint[0]!r}?)" if hint else ""))
        kind = kinds[0]
        out.extend(_FACTOR_PARSERS[kind](it, model, rod_parts))
    return tuple(out)


def _range(it: Field, unit: str, nominal: float, sym_key: str, range_key: str, values_key: str,
           positive=False):
    """(low, high, levels) from ``sym_key`` (+-), ``range_key`` [low, high] or ``values_key``."""
    keys = [k for k in (sym_key, range_key, values_key) if k]
    given = [k for k in keys if it.has(k)]
    if len(given) != 1:
        raise it.error(f"{len(given)} of {', '.join(keys)}", f"exactly one of them ({unit})")
    k = given[0]
    f = it.get(k)
    levels = ()
    if k == sym_key:
        t = f.number(f"a positive tolerance in {unit}", positive=True, max_abs=1e6)
        lo, hi = nominal - t, nominal + t
    elif k == range_key:
        lo, hi = f.vector(2, f"[low, high] in {unit}", max_abs=1e7)
        if not hi > lo:
            raise f.error(f"the range [{lo!r}, {hi!r}]", "low < high")
    else:
        items = f.list(f"a list of at least 2 values in {unit}", min_len=2)
        levels = tuple(x.number(f"a finite value in {unit}", max_abs=1e7) for x in items)
        if len(set(levels)) != len(levels):
            raise f.error("a value twice", "distinct values")
        lo, hi = min(levels), max(levels)
    if positive and not lo > 0:
        raise f.error(f"a lowest value of {lo!r}", f"positive values ({unit}: a rate must stay positive)")
    return lo, hi, levels


def _hardpoint_factors(it: Field, model, _rp, many: bool):
    key = "hardpoints" if many else "hardpoint"
    it.check_keys((key, "axes" if many else "axis", "tolerance_mm", "range_mm", "values_mm", "exclude", "name"))
    hp = list(model.hardpoints)
    f = it.get(key)
    if many:
        if isinstance(f.value, str) and f.value == "all":
            points = list(hp)
        else:
            points = [x.text("a hardpoint name") for x in f.list("all, or a list of hardpoint names", min_len=1)]
        excl = [x.text("a hardpoint name") for x in it.get("exclude", []).list("a list of hardpoint names")]
        for n, src in [(n, f) for n in points] + [(n, it.get("exclude")) for n in excl]:
            if n not in hp:
                raise src.error(f"the unknown hardpoint {n!r}",
                                "a hardpoint of the model (" + ", ".join(hp) + ")" + _hint(n, hp))
        points = [p for p in points if p not in excl]
        if not points:
            raise f.error("no hardpoint left after exclude", "at least one hardpoint")
        af = it.get("axes", list(AXES))
        axes = [x.text("x, y or z", choices=AXES) for x in af.list("a list of axes (x, y, z)", min_len=1)]
        if it.has("name"):
            raise it.get("name").error("a name for many factors", "no name (each is named <point>.<axis>_mm)")
    else:
        n = f.text("a hardpoint name")
        if n not in hp:
            raise f.error(f"the unknown hardpoint {n!r}", "a hardpoint of the model (" + ", ".join(hp) + ")"
                          + _hint(n, hp))
        points = [n]
        axes = [it.get("axis").text("x, y or z", choices=AXES)]
    lo, hi, levels = _range(it, "mm", 0.0, "tolerance_mm", "range_mm", "values_mm")
    out = []
    for p in points:
        for a in axes:
            name = it.get("name").text("a factor name") if (not many and it.has("name")) else f"{p}.{a}_mm"
            out.append(Factor(name, "hardpoint", (p, AXES.index(a)), 0.0, lo, hi, levels, line=it.line))
    return out


def _bushing_rate(it: Field, model, _rp):
    from ..model.elements import DIRECTIONS
    it.check_keys(("bushing_rate", "directions", "part", "scale", "values", "name"))
    f = it.get("bushing_rate")
    groups = model.bushing_groups()
    names = [b.name for b in model.bushings]
    t = f.text("a bushing group (" + ", ".join(groups) + "), all, or a bushing name")
    if t == "all":
        target = tuple(names)
    elif t in groups:
        target = tuple(b.name for b in model.bushings if b.group == t)
    elif t in names:
        target = (t,)
    else:
        raise f.error(f"the unknown bushing or group {t!r}",
                      "a group (" + ", ".join(groups) + "), all, or a bushing (" + ", ".join(names) + ")"
                      + _hint(t, list(groups) + names))
    dirs = tuple(x.text("a direction", choices=DIRECTIONS)
                 for x in it.get("directions", list(DIRECTIONS)).list("a list of directions", min_len=1))
    part = it.get("part", "all").text("all or nonlinear", choices=("all", "nonlinear"))
    lo, hi, levels = _range(it, "scale factor", 1.0, None, "scale", "values", positive=True)
    name = it.get("name", f"{t}.rate_scale").text("a factor name")
    return [Factor(name, "bushing_rate", target, 1.0, lo, hi, levels, dirs, part, it.line)]


def _rod_factor(role):
    def parse(it: Field, model, rod_parts):
        key = f"{role}_rate"
        it.check_keys((key, "scale", "values", "name"))
        f = it.get(key)
        rods = [s for s in model.spring_rods if s.role == role]
        t = f.text(f"a spring rod name (role {role})")
        hit = [s for s in model.spring_rods if s.name == t]
        if not hit or hit[0].role != role:
            raise f.error(f"the {role} {t!r}, which the model does not have",
                          f"a spring rod of role {role} (" + (", ".join(s.name for s in rods) or "none") + ")"
                          + _hint(t, [s.name for s in rods]))
        if t not in rod_parts:
            raise f.error(f"the {role} {t!r} of a model built in code (no YAML source to take its stops from)",
                          "a model loaded from a file")
        lo, hi, levels = _range(it, "scale factor", 1.0, None, "scale", "values", positive=True)
        name = it.get("name", f"{t}.rate_scale").text("a factor name")
        return [Factor(name, "rod_rate", (t,), 1.0, lo, hi, levels, line=it.line)]
    return parse


def _preload(it: Field, model, _rp):
    it.check_keys(("spring_preload", "tolerance_N", "range_N", "values_N", "name"))
    f = it.get("spring_preload")
    t = f.text("a spring rod name")
    if t not in [s.name for s in model.spring_rods]:
        raise f.error(f"the spring rod {t!r}, which the model does not have",
                      "one of " + ", ".join(s.name for s in model.spring_rods)
                      + _hint(t, [s.name for s in model.spring_rods]))
    lo, hi, levels = _range(it, "N (offset from the model's preload)", 0.0, "tolerance_N", "range_N", "values_N")
    name = it.get("name", f"{t}.preload_offset_N").text("a factor name")
    return [Factor(name, "rod_preload", (t,), 0.0, lo, hi, levels, line=it.line)]


def _anti_roll_bar(it: Field, model, _rp):
    """``{anti_roll_bar_rate: BAR, scale: [lo, hi] | values: [..]}``: a scale of the bar's torsional
    characteristic (its torsion bushing's twist curve; the pivots and drop links stay)."""
    it.check_keys(("anti_roll_bar_rate", "scale", "values", "name"))
    f = it.get("anti_roll_bar_rate")
    bars = [b.name for b in model.anti_roll_bars]
    t = f.text("an anti-roll bar name")
    if t not in bars:
        raise f.error(f"the anti-roll bar {t!r}, which the model does not have",
                      ("one of " + ", ".join(bars) + _hint(t, bars)) if bars else
                      "a model with an anti-roll bar (an axle file's anti_roll_bars, docs/axles.md)")
    lo, hi, levels = _range(it, "scale factor", 1.0, None, "scale", "values", positive=True)
    name = it.get("name", f"{t}.rate_scale").text("a factor name")
    return [Factor(name, "bar_rate", (t,), 1.0, lo, hi, levels, line=it.line)]


def _friction(it: Field, model, _rp):
    """``{friction: GROUP | all | BUSHING | SPRING_ROD, scale: [lo, hi] | values: [..]}``: a scale of
    the friction limits (force or torque) of the target's friction elements (docs/hysteresis.md)."""
    it.check_keys(("friction", "scale", "values", "name"))
    f = it.get("friction")
    with_fr = [b for b in model.bushings if b.friction]
    rods = [s for s in model.spring_rods if s.friction is not None]
    groups = sorted({b.group for b in with_fr})
    names = [b.name for b in with_fr] + [s.name for s in rods]
    t = f.text("a bushing group, all, or a bushing or spring rod with friction")
    if not names:
        raise f.error(f"the friction of {t!r} in a model without friction elements",
                      "a model whose bushings or spring rods have a friction field (docs/hysteresis.md)")
    if t == "all":
        target = tuple(names)
    elif t in groups:
        target = tuple(b.name for b in with_fr if b.group == t)
    elif t in names:
        target = (t,)
    else:
        raise f.error(f"the bushing, spring rod or group {t!r}, which has no friction elements",
                      "a group (" + ", ".join(groups) + "), all, or one of " + ", ".join(names)
                      + _hint(t, groups + names))
    lo, hi, levels = _range(it, "scale factor", 1.0, None, "scale", "values", positive=True)
    name = it.get("name", f"{t}.friction_scale").text("a factor name")
    return [Factor(name, "friction_scale", target, 1.0, lo, hi, levels, line=it.line)]


def _hint(name, names) -> str:
    from ..model.yamlio import did_you_mean
    return did_you_mean(name, names)


_FACTOR_PARSERS = {
    "hardpoint": lambda it, m, rp: _hardpoint_factors(it, m, rp, False),
    "hardpoints": lambda it, m, rp: _hardpoint_factors(it, m, rp, True),
    "bushing_rate": _bushing_rate,
    "spring_rate": _rod_factor("spring"),
    "trackrod_rate": _rod_factor("trackrod"),
    "spring_preload": _preload,
    "anti_roll_bar_rate": _anti_roll_bar,
    "friction": _friction,
}


# ------------------------------------------------------------------------------------------------
# design
# ------------------------------------------------------------------------------------------------
def _design(df: Field, factors) -> Design:
    df.mapping("a mapping with type (" + ", ".join(DESIGNS) + ")")
    kind = df.get("type").text("a design type", choices=DESIGNS)
    allowed = {"monte_carlo": ("samples", "seed", "distribution", "sigmas"),
               "latin_hypercube": ("samples", "seed"),
               "sobol": ("samples", "seed", "scramble"),
               "saltelli": ("samples", "seed", "scramble"),
               "full_factorial": ("levels",),
               "one_at_a_time": ("levels",)}[kind]
    required = ("samples",) if "samples" in allowed else ()
    df.check_keys(("type",) + allowed, required)
    d = {"kind": kind}
    if "samples" in allowed:
        d["samples"] = df.get("samples").integer("a whole number of samples, 1 or more", minimum=1)
    if "seed" in allowed:
        if not df.has("seed"):
            raise df.error("no seed", "a seed (a whole number): a study must give the same variants every time")
        d["seed"] = df.get("seed").integer("a whole number >= 0", minimum=0)
    if "distribution" in allowed:
        d["distribution"] = df.get("distribution", "uniform").text(choices=("uniform", "normal"))
        d["sigmas"] = df.get("sigmas", 3.0).number("a positive number of standard deviations", positive=True,
                                                    max_abs=10)
    if "scramble" in allowed:
        d["scramble"] = df.get("scramble", True).boolean()
    if "levels" in allowed:
        d["levels"] = df.get("levels", 2 if kind == "one_at_a_time" else 3).integer(
            "a whole number of levels, 2 or more", minimum=2)
    design = Design(**d)
    n = n_variants(design, factors)
    if n > MAX_VARIANTS:
        raise df.error(f"a design of {n} variants", f"at most {MAX_VARIANTS:,} variants")
    if kind in ("sobol", "saltelli") and design.samples & (design.samples - 1):
        raise df.get("samples").error(f"{design.samples} samples",
                                      "a power of 2 (Sobol sequences are balanced only then)")
    return design


def n_variants(design: Design, factors) -> int:
    d = len(factors)
    if design.kind == "saltelli":
        return design.samples * (d + 2)
    if design.kind == "full_factorial":
        return math.prod(len(f.levels) if f.levels else design.levels for f in factors)
    if design.kind == "one_at_a_time":
        return 1 + sum(len(_oat_levels(f, design)) for f in factors)
    return design.samples


def _oat_levels(f: Factor, design: Design) -> list:
    lv = f.levels if f.levels else tuple(np.linspace(f.low, f.high, design.levels))
    return [float(v) for v in lv if v != f.nominal]


def design_matrix(study: Study) -> np.ndarray:
    """The factor values of every variant (rows in variant order), a pure function of the study
    file (the seed included): every backend and every resume sees the same variants."""
    from scipy.stats import qmc
    fs = study.factors
    des = study.design
    d = len(fs)
    lo = np.array([f.low for f in fs])
    hi = np.array([f.high for f in fs])
    nom = np.array([f.nominal for f in fs])
    if des.kind == "monte_carlo":
        rng = np.random.default_rng(des.seed)
        if des.distribution == "uniform":
            return lo + rng.random((des.samples, d)) * (hi - lo)
        centre, sigma = (lo + hi) / 2, (hi - lo) / (2 * des.sigmas)
        return centre + sigma * rng.standard_normal((des.samples, d))
    if des.kind == "latin_hypercube":
        u = qmc.LatinHypercube(d=d, seed=des.seed).random(des.samples)
        return qmc.scale(u, lo, hi)
    if des.kind == "sobol":
        u = qmc.Sobol(d=d, scramble=des.scramble, seed=des.seed).random(des.samples)
        return qmc.scale(u, lo, hi)
    if des.kind == "saltelli":
        # Saltelli (2002/2010) with Sobol points, the row layout of SALib's sample.sobol with
        # calc_second_order=False: per base point j the rows A_j, AB_j^(1..d), B_j
        u = qmc.Sobol(d=2 * d, scramble=des.scramble, seed=des.seed).random(des.samples)
        A, B = u[:, :d], u[:, d:]
        rows = []
        for j in range(des.samples):
            rows.append(A[j])
            for i in range(d):
                ab = A[j].copy()
                ab[i] = B[j, i]
                rows.append(ab)
            rows.append(B[j])
        return qmc.scale(np.array(rows), lo, hi)
    if des.kind == "full_factorial":
        levels = [np.array(f.levels if f.levels else np.linspace(f.low, f.high, des.levels)) for f in fs]
        grids = np.meshgrid(*levels, indexing="ij")  # the last factor varies fastest
        return np.stack([g.ravel() for g in grids], axis=1)
    # one_at_a_time: the nominal variant first, then each factor through its levels alone
    rows = [nom.copy()]
    for i, f in enumerate(fs):
        for v in _oat_levels(f, des):
            r = nom.copy()
            r[i] = v
            rows.append(r)
    return np.array(rows)


def nominal_row(study: Study) -> np.ndarray:
    return np.array([f.nominal for f in study.factors])


def parse_factors(ff: Field, model) -> tuple:
    """``(factors, rod_parts)`` of a list of factors in the study language (``factors:`` of a
    study, ``parameters:`` of a fit) on ``model``: what :class:`~.evaluate.VariantBuilder` needs."""
    rod_parts = _rod_parts(model)
    factors = _factors(ff, model, rod_parts)
    names = set()
    for f in factors:
        if f.name in names:
            raise ConfigError(ff.file, f.line, ff.path, f"the factor name {f.name!r} twice",
                              "a unique name per factor (give `name:`)")
        names.add(f.name)
    return factors, rod_parts


__all__ = ["Study", "StudySource", "Factor", "Response", "Evaluation", "Design", "load_study", "study_from_text",
           "study_from_source", "design_matrix", "nominal_row", "n_variants", "DESIGNS", "FACTOR_KINDS",
           "parse_factors"]
