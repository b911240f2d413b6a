"""The live rig's library part: named commands in, warm-started equilibria out (no ROS).

A **command** is a set of named input values in SI units, the unit in the name, exactly as the
rig publishes its inputs on ``wheel/channels``: ``input/Fy_N``, ``input/Mz_Nm``, ``input/rack_m``,
``input/wheel_travel_m``, ``input/preload_factor``, ... (:func:`command_names`). A command gives
the **whole** input state: an input it does not name takes its default (0; ``preload_factor`` 1),
so that an answer depends on its own command only, never on which commands came before (apart from
the warm start, which changes nothing but the iteration count).

:class:`LiveSolver` turns a command into the sequence inputs (N, N*m, mm: the only unit conversion
of a command is m -> mm of the travels, :func:`command_inputs`), those into a
:class:`~virtual_kc.solver.LoadCase` with :func:`virtual_kc.kc.runner.load_case` (N*m -> N*mm, as
for every sequence), solves it warm-started from the previous converged equilibrium, and returns
the :class:`~virtual_kc.kc.stream.StepRecord` that every sink consumes. A command it cannot solve
gives a StepRecord with ``converged=False`` (the sinks publish it on ``status`` only) and the next
command starts again from the last converged state. A command that is not valid (an unknown name,
a non-finite value, a value beyond the documented limit of :data:`virtual_kc.kc.inputs.INPUTS`,
rack travel on a model without a rack, wheel travel without the wheel pad) raises
:class:`CommandError`, one line naming the input and what is wrong, and changes nothing.

The load structure is constant for a session, as in a sequence run (so a warm start ramps only the
increment): forces ``F*_N`` and moments ``M*_Nm`` act at the contact patch, ``F*_wc_N`` at the
wheel centre, directions fixed in the vehicle frame; with ``wheel_pad=True`` a stiff wheel pad
holds the contact patch at ``wheel_travel_m`` (displacement control) for the whole session.
The session is described by a generated test sequence (:func:`live_sequence`), which the run
folder and the recording carry as ``sequence.yaml``.

Names are parsed by :func:`split_command_name`: ``[input/][<wheel>.]<input>``. A single corner
takes no wheel prefix; an axle model will name its wheels there (``input/front_left.Fy_N``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from typing import Iterable, Mapping, Sequence as Seq

import numpy as np

from ..errors import VirtualKCError
from ..analysis.result import solve
from ..solver import SolverOptions
from .runner import LoadPlan, compliance_function, compliance_of
from .inputs import INPUTS, WHEEL_INPUT_KINDS, did_you_mean, input_spec
from .sequence import Sequence
from .sequence_file import sequence_from_text
from .stream import EQUILIBRIUM_TOLERANCE, StepRecord, step_record

COMMAND_PREFIX = "input/"
LIVE_PHASE = "live"
LOAD_AT = "contact_patch"
_M_TO_MM = 1000.0


class CommandError(VirtualKCError, ValueError):
    """A command that cannot be used (one line: the input, what was found, what is expected)."""


def si_input_name(name: str) -> tuple[str, float]:
    """The SI name of a sequence input and the factor from SI to the sequence unit:
    ``rack_mm`` -> (``rack_m``, 1000); ``Fy_N``, ``Mz_Nm``, ``preload_factor`` are unchanged (1)."""
    if name.endswith("_mm"):
        return name[:-3] + "_m", _M_TO_MM
    return name, 1.0


def command_name(name: str, wheel: str | None = None) -> str:
    """The command name of the sequence input ``name`` (``rack_mm`` -> ``input/rack_m``)."""
    si, _ = si_input_name(name)
    return COMMAND_PREFIX + (f"{wheel}.{si}" if wheel else si)


def split_command_name(name: str) -> tuple[str | None, str]:
    """``[input/][<wheel>.]<input>`` -> (wheel or None, SI input name)."""
    n = str(name)
    if n.startswith(COMMAND_PREFIX):
        n = n[len(COMMAND_PREFIX):]
    wheel, _, rest = n.rpartition(".")
    return (wheel or None), rest


def _has_rack(model) -> bool:
    return model.has_rack


def live_inputs(model, wheel_pad: bool = False) -> tuple:
    """The sequence inputs a live session on ``model`` takes, in the canonical order of
    :data:`INPUTS`: every force and moment, ``rack_mm`` (a model with a rack), ``wheel_travel_mm``
    (with the wheel pad) and ``preload_factor``; on an axle each wheel input also per wheel
    (``front_left.Fy_N``: that wheel only; unprefixed: every wheel, the sum where both are given)."""
    out = []
    for name, spec in INPUTS.items():
        if spec.kind == "rack" and not _has_rack(model):
            continue
        if spec.kind == "steer" and getattr(model, "steering", None) is None:
            continue
        if spec.kind == "steer_torque":  # the free wheel is a rig mode of a whole run (a sequence), not a command
            continue
        if spec.kind == "travel" and not wheel_pad:
            continue
        out.append(name)
        if getattr(model, "is_axle", False) and spec.kind in WHEEL_INPUT_KINDS:
            out.extend(f"{w.name}.{name}" for w in model.wheels)
    return tuple(out)


def command_names(model, wheel_pad: bool = False) -> tuple:
    """The command names a live session on ``model`` accepts (``input/Fx_N``, ...)."""
    return tuple(command_name(n) for n in live_inputs(model, wheel_pad))


_SEQUENCE = """\
# Generated by virtual_kc.kc.live: the inputs of a live rig session (not a test sequence to run).
# Every command gives the whole input state: an input it does not name takes the value below.
# Command names are SI with the unit in the name: input/Fy_N, input/Mz_Nm, input/rack_m, ...
name: live
description: Live rig session on {model_name}{pad}
{model_line}base:
{base}
load_at: contact_patch
phases:
  - name: live
    steps:
      - {{label: command}}
"""


def live_sequence(model, wheel_pad: bool = False) -> Sequence:
    """The generated :class:`Sequence` that describes a live session (its inputs and defaults)."""
    from pathlib import Path

    names = live_inputs(model, wheel_pad)
    base = "\n".join(f"  {n}: {input_spec(n).default:g}" for n in names)
    # a JSON string is a YAML double-quoted scalar: any path reads back as itself
    model_line = f"model: {json.dumps(str(model.file))}\n" if model.file and Path(model.file).is_file() else ""
    text = _SEQUENCE.format(model_name=model.name, model_line=model_line, base=base,
                            pad=", wheel pad (displacement control)" if wheel_pad else "")
    return sequence_from_text(text, "<live>")


def _limit_text(spec) -> str:
    if spec.kind == "preload":
        return f"between 0 and {spec.max_abs:g}"
    _, f = si_input_name(spec.name)
    unit = si_input_name(spec.name)[0].rpartition("_")[2]
    return f"|value| <= {spec.max_abs / f:g} {unit}"


def command_inputs(names: Seq[str], values: Seq[float], allowed: Seq[str], *,
                   rack: bool = True, wheel_pad: bool = False) -> dict:
    """The sequence inputs (N, N*m, mm; defaults for the inputs not named) of one command.

    ``names``/``values``: the command (``JointState.name``/``position``); ``allowed``: the session's
    sequence inputs (:func:`live_inputs`). Raises :class:`CommandError` for a name that is unknown,
    given twice or not available on this model/session, a value that is not finite or beyond
    its documented limit, or names and values of different lengths."""
    names, values = list(names), list(values)
    if len(names) != len(values):
        raise CommandError(f"command: {len(names)} names but {len(values)} positions; expected "
                           "one position per name")
    by_si = {si_input_name(n)[0]: n for n in allowed}
    out = {n: float(input_spec(n).default) for n in allowed}
    wheels = sorted({n.split(".", 1)[0] for n in allowed if "." in n})  # an axle's wheel names
    seen = set()
    for raw, value in zip(names, values):
        wheel, si = split_command_name(raw)
        if wheel is not None and not wheels:
            raise CommandError(f"command: input {raw!r}: found the wheel prefix {wheel!r}; expected "
                               "no wheel prefix (the model is a single corner): e.g. input/Fy_N")
        if wheel is not None and wheel not in wheels:
            raise CommandError(f"command: input {raw!r}: found the wheel prefix {wheel!r}; expected a wheel "
                               f"of the model ({', '.join(wheels)}) or none (every wheel)"
                               f"{did_you_mean(wheel, wheels)}")
        name = by_si.get(si if wheel is None else f"{wheel}.{si}")
        if name is None:
            if si == "rack_m" and not rack:
                why = "rack travel on a model without a rack"
            elif si == "wheel_travel_m" and not wheel_pad:
                why = "wheel travel without the wheel pad (start the rig with --wheel-pad)"
            else:
                choices = [command_name(n) for n in allowed]
                why = (f"the unknown input {raw!r}; expected one of {', '.join(choices)}"
                       f"{did_you_mean(COMMAND_PREFIX + si, choices)}")
                raise CommandError(f"command: found {why}")
            raise CommandError(f"command: input {raw!r}: found {why}")
        if raw in seen or name in seen:
            raise CommandError(f"command: input {raw!r} given twice; expected each input once")
        seen.update((raw, name))
        spec = input_spec(name)
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise CommandError(f"command: input {raw!r}: found {value!r}; expected a number") from None
        _, factor = si_input_name(name)
        if not math.isfinite(v):
            raise CommandError(f"command: input {raw!r}: found {v!r}; expected a finite number "
                               f"({_limit_text(spec)})")
        v *= factor  # SI -> the sequence unit (m -> mm); N and N*m stay
        bad = (v < 0 or v > spec.max_abs) if spec.kind == "preload" else abs(v) > spec.max_abs
        if bad:
            raise CommandError(f"command: input {raw!r}: found {float(value):g}, beyond the limit; "
                               f"expected {_limit_text(spec)}")
        out[name] = v
    return out


@dataclass
class LiveSolver:
    """Solves commands one after the other, each warm-started from the last converged one.

    ``model``: a SuspensionModel. ``wheel_pad``: displacement control (``input/wheel_travel_m``).
    ``compliance``: compute each answer's wheel-centre compliance (the CSV's ``C_*`` columns), as
    a sequence run does. Use :meth:`step` (parse and solve a command) or :meth:`parse` then
    :meth:`solve`.
    """

    model: object
    wheel_pad: bool = False
    solver_options: SolverOptions | None = None
    compliance: bool = True

    def __post_init__(self):
        self.sequence = live_sequence(self.model, self.wheel_pad)
        self.sequence.check_model(self.model)
        self.inputs = self.sequence.inputs
        self.names = tuple(command_name(n) for n in self.inputs)
        self._plan = LoadPlan(self.model, self.sequence)
        self._options = self.solver_options or SolverOptions()
        self._comp = compliance_function() if self.compliance else None
        self._rack = _has_rack(self.model)
        self.last = None  # the last converged SolveResult: the next command's warm start
        self._pending = None  # (record, result) of a solve whose compliance is deferred
        self.index = 0  # answers given (the next StepRecord's index)

    def parse(self, names: Seq[str], values: Seq[float]) -> dict:
        """The sequence inputs of a command (see :func:`command_inputs`); raises CommandError."""
        return command_inputs(names, values, self.inputs, rack=self._rack, wheel_pad=self.wheel_pad)

    def solve(self, inputs: Mapping[str, float], label: str | None = None, *,
              defer_compliance: bool = False, on_equilibrium=None) -> StepRecord:
        """Solve one parsed command; the record's ``converged`` says whether it is an answer.

        ``defer_compliance``: leave ``compliance_6x6`` out (None) for now; :meth:`with_compliance`
        adds it (the live rig publishes the pose first, then completes the record).
        ``on_equilibrium(index, result)``: called with the record's index and the
        :class:`~virtual_kc.analysis.result.SolveResult` as soon as the solve converged, passed
        the global equilibrium check of every record (:func:`~virtual_kc.kc.stream.step_record`)
        and gave a finite pose of every wheel, before the rest of the record (channels, geometry
        metrics, element states) is made: the live rig publishes the wheel poses then."""
        load = self._plan.load_case(inputs, LOAD_AT)
        res = solve(self.model, load, start=self.last, options=self._options)
        index = self.index
        if on_equilibrium is not None and res.converged and res.balanced(EQUILIBRIUM_TOLERANCE):
            wheels = res.wheel_states
            if all(np.isfinite(w.centre_mm).all() and np.isfinite(w.rotation).all() for w in wheels.values()):
                on_equilibrium(index, res)
        rec = self.record(index, inputs, res, label, compliance=not defer_compliance)
        self.index += 1
        self._pending = (rec, res) if defer_compliance else None
        if rec.ok:
            self.last = res
        return rec

    def record(self, index: int, inputs: Mapping[str, float], res, label: str | None = None, *,
               compliance: bool = True) -> StepRecord:
        """The StepRecord of the solved command ``inputs`` (``res``: its SolveResult) as answer
        ``index``: what :meth:`solve` returns (the plant profile, :mod:`virtual_kc.kc.plant`,
        makes the full answer of its own solves with it)."""
        return step_record(index, label or f"command/{index}", LIVE_PHASE,
                           {n: float(inputs[n]) for n in self.inputs}, res,
                           compliance=compliance_of(self._comp, res) if compliance else None,
                           extra={"direction": "step", "load_at": LOAD_AT})

    def with_compliance(self, rec: StepRecord) -> StepRecord:
        """``rec`` (the last :meth:`solve` with ``defer_compliance``) with its compliance: the
        record :meth:`solve` would have returned."""
        pending, res = self._pending or (None, None)
        if pending is not rec:
            raise ValueError("with_compliance: not the record of the last solve(defer_compliance=True)")
        self._pending = None
        if self._comp is None:
            return rec
        return replace(rec, compliance_6x6=compliance_of(self._comp, res))

    def step(self, names: Seq[str], values: Seq[float], label: str | None = None) -> StepRecord:
        return self.solve(self.parse(names, values), label)


def solve_commands(model, commands: Iterable[tuple[Seq[str], Seq[float]]], *,
                   wheel_pad: bool = False, **kw) -> Iterable[StepRecord]:
    """The answers to ``(names, values)`` commands in order, as the live rig gives them (a
    command that is not valid raises CommandError)."""
    live = LiveSolver(model, wheel_pad=wheel_pad, **kw)
    for names, values in commands:
        yield live.step(names, values)


__all__ = ["COMMAND_PREFIX", "CommandError", "LiveSolver", "command_inputs", "command_name",
           "command_names", "live_inputs", "live_sequence", "si_input_name", "solve_commands",
           "split_command_name"]
