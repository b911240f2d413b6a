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

import fnmatch
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import ConfigError
from .gradients import GradientRequest
from .inputs import INPUTS, WHEEL_INPUT_KINDS, InputSpec, did_you_mean as _did_you_mean, input_spec, split_input  # noqa: F401 - re-exported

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
    "steering_system": "a steering system (steering:, docs/steering.md)",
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
        if any(self._uses_nonzero("swa_deg")) and getattr(model, "steering", None) is None:
            raise ConfigError(self.file, self.lines.get("swa_deg"), self.input_paths.get("swa_deg", "swa_deg"),
                              f"a steering-wheel angle on the model {model.name!r}, which has no steering system",
                              "a model with a steering: block (docs/steering.md), or rack_mm for its rack")
        if "swt_Nm" in self.inputs:
            if getattr(model, "steering", None) is None:
                raise ConfigError(self.file, self.lines.get("swt_Nm"), self.input_paths.get("swt_Nm", "swt_Nm"),
                                  f"a steering-wheel torque on the model {model.name!r}, which has no steering system",
                                  "a model with a steering: block (docs/steering.md)")
            held = [n for n in ("swa_deg", "rack_mm") if any(self._uses_nonzero(n))]
            if held:
                raise ConfigError(self.file, self.lines.get(held[0]), self.input_paths.get(held[0], held[0]),
                                  f"{held[0]} with swt_Nm (the wheel held and free at once)",
                                  "either swa_deg / rack_mm (the wheel held) or swt_Nm (the wheel free)")
        if any(self._uses_nonzero("rack_mm")) and not model.has_rack:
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
        return model.has_rack
    if requirement == "steering_system":
        return getattr(model, "steering", None) is not None
    return bool(model.anti_roll_bars)  # anti_roll_bar


def _has_text(model, requirement: str) -> str:
    """What ``model`` has instead of the requirement, for the error."""
    if requirement == "left_right_wheels":
        ws = ", ".join(f"{w.name} ({w.side})" for w in model.wheels)
        return f"{len(model.wheels)} wheel{'s' if len(model.wheels) != 1 else ''}: {ws}"
    if requirement == "rack":
        return "no bushing connected to the rack"
    if requirement == "steering_system":
        return "no steering system"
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


def phase_len(ph: Phase) -> int:
    n = ph.sweeps[0].steps if ph.sweeps else len(ph.explicit)
    if ph.up_down:
        n += n - 1
    n += ph.hold
    n *= ph.repeat
    for _, v in ph.for_each:
        n *= len(v)
    return n


__all__ = ["REQUIREMENTS", "INPUTS", "InputSpec", "input_spec", "split_input", "WHEEL_INPUT_KINDS", "Sequence", "Phase", "Sweep", "ExplicitStep", "ParameterSpec", "GradientRequest", "StepSpec", "DEFAULT_MODEL", "phase_len"]
