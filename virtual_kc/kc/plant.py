"""The live rig's plant profile (``rig --live --profile plant``): one compact answer per command.

A driving simulator running at 1 kHz takes from the suspension the wheels' poses and a few
channels, not the whole K&C answer. :class:`PlantSolver` answers each command (the commands of
:mod:`virtual_kc.kc.live`, parsed and checked by :class:`~virtual_kc.kc.live.LiveSolver`) with one
flat vector of floats, :func:`plant_names` in that order:

``status``
    :data:`SOLVED` (0), :data:`NOT_CONVERGED` (1) or :data:`REJECTED` (2);
per wheel, in the model's wheel order, with the wheel's channel prefix (``front_left.`` on an
axle, none on a single corner):
``x_m``, ``y_m``, ``z_m``
    the wheel centre in the vehicle frame (REP-103: X forward, Y left, Z up), m;
``qx``, ``qy``, ``qz``, ``qw``
    the wheel frame's orientation in the vehicle frame (the quaternion of ``wheel/pose``);
``dX_m``, ``dY_m``, ``dZ_m``, ``dCamber_rad``, ``dSWA_rad``, ``dToe_rad``
    the six wheel channels (:data:`virtual_kc.solver.result.WHEEL_CHANNELS`) in SI.

Every value is the one the full answer publishes (``wheel/pose`` and ``wheel/channels``), made by
the same float operations from the same solve: bit for bit equal (tests/test_plant.py). An answer
that is not :data:`SOLVED` carries the values of the last solved answer (the state the next
command starts from; before any, those of the empty command, every input at its default): a
bench must read ``status`` first. Never NaN.

The solve is the full profile's: the solver's Newton iteration warm-started from the last solved
equilibrium, starting with that equilibrium's factorised Jacobian (the chord method, reused while
it contracts the residual, ``SolverOptions.reuse_tangent``), to the solver's tolerance; a command
is solved when the solve converged, passes the global equilibrium check
(:data:`~virtual_kc.kc.stream.EQUILIBRIUM_TOLERANCE`) and gives a finite pose of every wheel. The
full answer of a command (:meth:`PlantSolver.record`, the StepRecord every sink consumes) is made
from that very solve, so it is the exact answer, never an interpolation.

:func:`rebuild` replays a session's recorded commands through the same chain (the same warm
starts, so the same bits) and yields every command's plant vector and full answer: the offline
rebuild of ``virtual-kc run --commands RUN_FOLDER``.
"""
from __future__ import annotations

import math
from typing import Iterable, Iterator, Mapping, Sequence as Seq

import numpy as np

from ..analysis.result import solve
from ..model.quaternions import quat_from_matrix
from ..solver import SolverOptions
from ..solver.result import wheel_angles_deg
from .inputs import input_spec
from .live import LOAD_AT, CommandError, LiveSolver, si_input_name, split_command_name
from .runner import LoadPlan
from .stream import EQUILIBRIUM_TOLERANCE, StepRecord

SOLVED, NOT_CONVERGED, REJECTED = 0, 1, 2
STATUS_TEXT = {SOLVED: "solved", NOT_CONVERGED: "not converged", REJECTED: "rejected"}
STATUS_NAME = "status"
POSE_FIELDS = ("x_m", "y_m", "z_m", "qx", "qy", "qz", "qw")
CHANNEL_FIELDS = ("dX_m", "dY_m", "dZ_m", "dCamber_rad", "dSWA_rad", "dToe_rad")
WHEEL_FIELDS = POSE_FIELDS + CHANNEL_FIELDS
_MM = 1e-3


def plant_names(model) -> tuple:
    """The names of the plant vector of ``model``, in order (see the module docstring)."""
    return (STATUS_NAME,) + tuple(model.channel_prefix(w) + f for w in model.wheels for f in WHEEL_FIELDS)


def _wheel_plan(model) -> tuple:
    """Per wheel: (name, side sign, design centre (mm), declared spin axis?, static camber and toe
    (deg) of a declared axis)."""
    out = []
    for w in model.wheels:
        static = w.static_angles_deg if w.spin_axis is not None else (0.0, 0.0)
        out.append((w, w.name, w.side_sign, model.hardpoints[w.centre], w.spin_axis is not None, static))
    return tuple(out)


def fill_wheel_values(plan: tuple, wheels: Mapping, out: np.ndarray) -> None:
    """Write every wheel's 13 plant values (from ``wheels``, SolveResult.wheel_states) into
    ``out[1:]``, with the float operations of the full answer (``wheel/pose``: the centre times
    1e-3 and the quaternion of the wheel frame; ``wheel/channels``: the channel of
    :attr:`SolveResult.channels` in deg or mm, then to rad or m)."""
    k = 1
    radians = math.radians
    for w, name, s, c0, declared, (camber0, toe0) in plan:
        st = wheels[name]
        c = st.centre_mm
        q = quat_from_matrix(st.rotation)
        d = c - c0
        if not declared:
            rx, ry, rz = np.rad2deg(st.angles_rad)
            dcamber, dswa, dtoe = float(-s * rx), float(-ry), float(-s * rz)
        else:
            camber, dswa, toe = wheel_angles_deg(w, st.rotation)
            dcamber, dtoe = camber - camber0, toe - toe0
        out[k:k + 13] = (float(c[0]) * _MM, float(c[1]) * _MM, float(c[2]) * _MM, q[0], q[1], q[2], q[3],
                         float(d[0]) * _MM, float(d[1]) * _MM, float(d[2]) * _MM,
                         radians(dcamber), radians(dswa), radians(dtoe))
        k += 13


class PlantSolver:
    """Solves commands one after the other for the plant profile (see the module docstring).

    ``model``, ``wheel_pad``, ``solver_options``: as :class:`~virtual_kc.kc.live.LiveSolver`
    (whose parsing, limits and full StepRecord this uses). :attr:`values` is the plant vector of
    the last answer (one array, overwritten by every command: copy it to keep it); :attr:`index`
    the number of commands answered (rejected ones are not counted, as in the full profile)."""

    def __init__(self, model, wheel_pad: bool = False, solver_options: SolverOptions | None = None,
                 compliance: bool = True):
        self.model = model
        self.wheel_pad = wheel_pad
        self.live = LiveSolver(model, wheel_pad=wheel_pad, solver_options=solver_options, compliance=compliance)
        self.sequence = self.live.sequence
        self.inputs = self.live.inputs
        self.names = plant_names(model)
        self._plan = LoadPlan(model, self.sequence)
        self._options = solver_options or SolverOptions()
        self._wheels = _wheel_plan(model)
        self.values = np.zeros(len(self.names))
        self._parse_plans = {}
        self._by_si = {si_input_name(n)[0]: n for n in self.inputs}
        self._defaults = {n: float(input_spec(n).default) for n in self.inputs}
        self.last = None  # the last solved SolveResult: the next command's warm start
        self.index = 0
        # the held values before any command is solved: those of the empty command
        first = solve(model, self._plan.load_case(self.parse([], []), LOAD_AT), options=self._options)
        if self._solved(first):
            fill_wheel_values(self._wheels, first.wheel_states, self.values)

    def parse(self, names: Seq[str], values: Seq[float]) -> dict:
        """The sequence inputs of a command; raises :class:`~virtual_kc.kc.live.CommandError`.

        The result of :meth:`LiveSolver.parse <virtual_kc.kc.live.LiveSolver.parse>` (the same
        dict, the same floats), with the names' mapping worked out once per set of names: a bench
        sends the same names every command. Anything the fast path does not take (a name set that
        is refused, a value that is not finite, beyond its limit or not a number) goes through
        ``LiveSolver.parse``, which raises the error."""
        try:
            key = tuple(names)
            plan = self._parse_plans.get(key)
            if plan is None:
                plan = self._parse_plan(key)
            if plan is not False and len(values) == len(plan):
                out = dict(self._defaults)
                isfinite = math.isfinite
                for (name, factor, preload, max_abs), value in zip(plan, values):
                    v = float(value)
                    if not isfinite(v):
                        break
                    v *= factor
                    if (v < 0 or v > max_abs) if preload else abs(v) > max_abs:
                        break
                    out[name] = v
                else:
                    return out
        except (TypeError, ValueError):
            pass
        return self.live.parse(names, values)

    def _parse_plan(self, key: tuple):
        """Per name of ``key``: (sequence input, SI -> sequence unit factor, preload?, limit); False
        for a set of names that :func:`command_inputs` refuses whatever the values."""
        if len(self._parse_plans) > 64:
            self._parse_plans.clear()
        def probe(raw):  # a value every input takes: 1 for the preload factor, else 0
            wheel, si = split_command_name(raw)
            name = self._by_si.get(si if wheel is None else f"{wheel}.{si}")
            spec = input_spec(name) if name is not None else None
            return 1.0 if spec is not None and spec.kind == "preload" else 0.0

        try:
            self.live.parse(key, [probe(n) for n in key])
        except CommandError:
            self._parse_plans[key] = False
            return False
        plan = []
        for raw in key:
            wheel, si = split_command_name(raw)
            name = self._by_si[si if wheel is None else f"{wheel}.{si}"]
            spec = input_spec(name)
            plan.append((name, si_input_name(name)[1], spec.kind == "preload", spec.max_abs))
        self._parse_plans[key] = plan = tuple(plan)
        return plan

    @staticmethod
    def _solved(res) -> bool:
        if not (res.converged and res.balanced(EQUILIBRIUM_TOLERANCE)):
            return False
        return all(np.isfinite(w.centre_mm).all() and np.isfinite(w.rotation).all()
                   for w in res.wheel_states.values())

    def solve(self, inputs: Mapping[str, float]):
        """Solve one parsed command: ``(status, result)``; :attr:`values` holds its plant vector
        (status first). The next command starts from this one's equilibrium if it was solved."""
        res = solve(self.model, self._plan.load_case(inputs, LOAD_AT), start=self.last, options=self._options)
        self.index += 1
        values = self.values
        if self._solved(res):
            fill_wheel_values(self._wheels, res.wheel_states, values)
            self.last = res
            status = SOLVED
        else:
            status = NOT_CONVERGED
        values[0] = status
        return status, res

    def reject(self) -> None:
        """Mark the answer to a command that was refused (:attr:`values` keeps the last solved
        answer's wheels)."""
        self.values[0] = REJECTED

    def record(self, index: int, inputs: Mapping[str, float], res) -> StepRecord:
        """The full answer (every sink's StepRecord, with the compliance) of answer ``index``,
        made from its own solve ``res``: the record the full profile gives that command."""
        return self.live.record(index, inputs, res)


def rebuild(model, commands: Iterable[tuple[Seq[str], Seq[float]]], *, wheel_pad: bool = False,
            full: bool = True) -> Iterator[tuple]:
    """Replay ``(names, values)`` commands as the plant profile answered them: per command
    ``(status, plant vector (a copy), StepRecord or None, CommandError or None)``; the StepRecord
    (``full``) is the full answer of a command that was not refused, from the same solve."""
    plant = PlantSolver(model, wheel_pad=wheel_pad)
    for names, values in commands:
        try:
            inputs = plant.parse(names, values)
        except CommandError as e:
            plant.reject()
            yield REJECTED, plant.values.copy(), None, e
            continue
        index = plant.index
        status, res = plant.solve(inputs)
        yield status, plant.values.copy(), plant.record(index, inputs, res) if full else None, None


__all__ = ["PlantSolver", "plant_names", "rebuild", "fill_wheel_values", "SOLVED", "NOT_CONVERGED", "REJECTED",
           "STATUS_TEXT", "STATUS_NAME", "POSE_FIELDS", "CHANNEL_FIELDS", "WHEEL_FIELDS"]
