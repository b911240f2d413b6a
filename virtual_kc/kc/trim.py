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
``<wheel>.Fz_N``. :func:`virtual_kc.kc.runner.resolve_design` does it against a model (``run``, the rig and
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
    from .sequence_file import input_value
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
    return input_value(Field(v, seq.file, None, f"--set {name}"), input_name, seq.parameters)


def apply_overrides(seq, overrides):
    """A copy of ``seq`` with the ``--set`` overrides (pairs of name and value text) applied; the
    copy remembers them (``Sequence.overrides``) for the run's metadata and report."""
    if not overrides:
        return seq
    from .inputs import did_you_mean as _did_you_mean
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


__all__ = ["parse_set", "settable", "apply_overrides", "DESIGN",
           "RIDE_HEIGHT_LIMIT_MM", "OPTION"]
