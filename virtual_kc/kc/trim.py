"""Trim: command-line overrides of a sequence's base values and sweep bounds, and the ``design`` load.

``--set NAME=VALUE`` (``virtual-kc run``, ``rig``, ``virtual-kc study``; repeatable) changes a
loaded :class:`~virtual_kc.kc.sequence.Sequence` before it runs, nothing else:

``NAME=VALUE``
    the base value of an input or parameter the sequence's ``base:`` holds (``Fz_N=4367``,
    ``spring_rate_scale=100``, ``front_left.Fz_N=4000``);
``sweep.INPUT.from=VALUE``, ``sweep.INPUT.to=VALUE``
    a bound of the sweep of ``INPUT`` (``sweep.Fy_N.to=6000``), in every phase that sweeps it.

The values are checked as the sequence file's are (units and limits of the input). A name the
sequence does not have is an error that lists the names it has, with a did-you-mean.

``design`` (``--set Fz_N=design``, or ``base: {Fz_N: design}`` in a sequence file) is the wheel
load that the model's spring preloads hold at zero wheel travel: the pad force of one step solved
with every wheel's travel held at 0 (displacement control), at the sequence's base rack travel,
preload factor and parameters. It is found per wheel; on an axle whose wheels hold the same load
(a mirrored pair) that one value is the base ``Fz_N``, otherwise each wheel gets its own
``<wheel>.Fz_N``. :func:`resolve_design` does it against a model (``run``, the rig and
:func:`~virtual_kc.kc.runner.iter_steps` call it; a study resolves it on its nominal model).
"""
from __future__ import annotations

from dataclasses import replace
from types import MappingProxyType

from ..errors import ConfigError
from ..model.yamlio import Field

DESIGN = "design"
DESIGN_INPUT = "Fz_N"  # the one input ``design`` stands for
RIDE_HEIGHT_LIMIT_MM = 5.0  # the static step further than this from design height warns
OPTION = f"--set {DESIGN_INPUT}={DESIGN}"


def parse_set(texts, where: str = "--set") -> tuple:
    """``("NAME=VALUE", ...)`` -> ``(("NAME", "VALUE"), ...)``; a malformed one is a ValueError."""
    out = []
    for t in texts or ():
        t = str(t).strip()
        name, eq, value = t.partition("=")
        name, value = name.strip(), value.strip()
        if not eq or not name or not value:
            raise ValueError(f"{where} {t!r}: expected NAME=VALUE, e.g. Fz_N=4367, Fz_N=design or "
                             "sweep.Fy_N.to=6000")
        out.append((name, value))
    return tuple(out)


def settable(seq) -> list:
    """The names ``--set`` accepts on ``seq``: its base inputs and parameters, then the bounds
    of its sweeps."""
    names = list(seq.base)
    for ph in seq.phases:
        for sw in ph.sweeps:
            for b in ("from", "to"):
                n = f"sweep.{sw.input}.{b}"
                if n not in names:
                    names.append(n)
    return names


def _error(seq, name, found, expected) -> ConfigError:
    return ConfigError(seq.file, None, f"--set {name}", found, expected)


def _value(seq, name: str, text: str, input_name: str, allow_design: bool):
    from .sequence import _input_value
    if text == DESIGN:
        if not allow_design:
            raise _error(seq, name, f"the keyword {DESIGN!r}",
                         f"a number ({DESIGN!r} stands for the base {DESIGN_INPUT} only: the wheel load "
                         "at design height)")
        return DESIGN
    try:
        v = float(text)
    except ValueError:
        v = text
    return _input_value(Field(v, seq.file, None, f"--set {name}"), input_name, seq.parameters)


def apply_overrides(seq, overrides):
    """A copy of ``seq`` with the ``--set`` overrides (pairs of name and value text) applied; the
    copy remembers them (``Sequence.overrides``) for the run's metadata and report."""
    if not overrides:
        return seq
    from .sequence import _did_you_mean
    names = settable(seq)
    base = dict(seq.base)
    design = set(seq.design)
    phases = list(seq.phases)
    for name, text in overrides:
        if name.startswith("sweep."):
            parts = name.split(".")
            inp, bound = ".".join(parts[1:-1]), parts[-1]
            if name not in names:
                raise _error(seq, name, f"the unknown name {name!r}",
                             "one of " + ", ".join(names) + _did_you_mean(name, names))
            v = _value(seq, name, text, inp, False)
            for i, ph in enumerate(phases):
                if any(s.input == inp for s in ph.sweeps):
                    sweeps = tuple(replace(s, **{"start" if bound == "from" else "stop": v})
                                   if s.input == inp else s for s in ph.sweeps)
                    for s in sweeps:
                        if s.steps == 1 and s.start != s.stop:
                            raise _error(seq, name, f"a sweep of 1 point from {s.start:g} to {s.stop:g}",
                                         "the same from and to for a one-point sweep")
                    phases[i] = replace(ph, sweeps=sweeps)
            continue
        if name not in seq.base:
            swept = [n for n in names if n.startswith(f"sweep.{name}.")]
            hint = f" (did you mean {swept[-1]!r}?)" if swept else _did_you_mean(name, names)
            used = name in seq.inputs
            raise _error(seq, name, f"the name {name!r}, which the sequence's base does not hold"
                         + (" (it is set in its phases)" if used else ""),
                         "one of " + ", ".join(names) + hint)
        v = _value(seq, name, text, name, name == DESIGN_INPUT)
        if v == DESIGN:
            design.add(name)
            base[name] = float("nan")
        else:
            design.discard(name)
            base[name] = v
    return replace(seq, base=MappingProxyType(base), phases=tuple(phases), design=tuple(sorted(design)),
                   overrides=tuple(seq.overrides) + tuple((n, t) for n, t in overrides))


def design_loads(model, seq) -> dict:
    """``{wheel name: N}``: the wheel load each wheel's spring preloads hold at zero wheel travel
    (the pad force with every wheel's pad at travel 0), at the base rack travel, preload factor
    and parameters of ``seq``. A ConfigError when that step does not converge."""
    from .runner import iter_steps
    from .sequence import ExplicitStep, Phase, split_input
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
    from .sequence import _input_order, split_input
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
        inputs = _input_order(used) + tuple(seq.parameters)
    return replace(seq, base=MappingProxyType(base), inputs=inputs, design=(),
                   design_loads=MappingProxyType(loads))


__all__ = ["parse_set", "settable", "apply_overrides", "design_loads", "resolve_design", "DESIGN",
           "RIDE_HEIGHT_LIMIT_MM", "OPTION"]
