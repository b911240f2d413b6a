"""What :func:`virtual_kc.solve` returns: the solved state with its K&C channels.

:class:`SolveResult` is the solver's :class:`~virtual_kc.solver.result.Equilibrium` (unknowns,
poses, element forces, reactions, ``converged``, iterations, residual) plus the geometry metrics of
:mod:`.metrics` (caster, kingpin, scrub, roll centre, swing arms, ...), which need the exact tangent
and a few linear solves: :attr:`SolveResult.channels` is every channel a K&C rig reports for the
state. :func:`solve` is the solver's Newton-Raphson (:func:`virtual_kc.solver.solve`) returning one.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from ..solver.newton import DEFAULT_OPTIONS, SolverOptions
from ..solver.newton import solve as solve_equilibrium
from ..solver.result import Equilibrium
from .steering import steering_geometry_channels
from .metrics import axle_roll_centre, carrier_twists, nan_metrics, state_metrics


class SolveResult(Equilibrium):
    """The outcome of :func:`virtual_kc.solve`, like scipy's OptimizeResult: it tells the truth.

    ``converged``, ``message``, ``iterations`` (Newton iterations, all load steps), ``substeps``
    (accepted load steps), ``residual_N`` / ``residual_Nmm`` (max |f| of the force and the moment
    balances), ``load_fraction`` (1.0 when converged; how far it got otherwise), ``solve_ms``
    (:class:`~virtual_kc.solver.result.Equilibrium`), and :attr:`channels`.
    """

    @cached_property
    def channels(self) -> dict:
        """The K&C channels of this state (see the module docstring for signs), config units.

        Per wheel: the wheel channels (and its pad force), named with the wheel's prefix on an
        axle (``front_left.dToe_deg``) and without on a single corner (``dToe_deg``); then every
        spring rod's force and deformation, ``rack_force_N``, the geometry metrics
        (:attr:`geometry`), an axle's roll and each anti-roll bar's twist and torque, and a steering
        system's channels (:mod:`.steering`, docs/steering.md)."""
        head, tail = self._kc_channels
        if self.model.steering is not None and self.model.left_right_wheels is not None:
            return {**head, **self.geometry, **tail, **steering_geometry_channels(self, self.geometry, tail, solve)}
        return {**head, **self.geometry, **tail}

    @cached_property
    def geometry(self) -> dict:
        """Geometry metrics of this state (caster, kingpin inclination, scrub, roll centre, ...; see
        :mod:`virtual_kc.analysis.metrics`), config units, per wheel with its channel prefix; on an axle of
        a left and a right wheel also the axle's kinematic roll centre from both sides' front-view
        lines (``axle_roll_centre_height_mm`` above the ground the contact patches stand on,
        ``axle_roll_centre_y_mm``) and each anti-roll bar's motion ratio per wheel
        (``<wheel>.<bar>.motion_ratio_deg_per_mm``: its arm's turn about the bar axis per mm of that
        wheel's bump, under the same vertical contact-patch force). NaN where the tangent is
        singular."""
        m = self.model
        out = {}
        try:
            J = self.exact_tangent
            responses = self.wheel_responses
            twists = {}
            for i, w in enumerate(m.wheels):
                p = m.channel_prefix(w)
                tw = twists[w.name] = carrier_twists(m, self.x, self.action, J, wheel=w,
                                                     bump_dU=None if responses is None else responses[1][:, i])
                out.update({p + k: v for k, v in state_metrics(self, J, wheel=w, side_sign=w.side_sign,
                                                               twists=tw).items()})
                for bar in m.anti_roll_bars:  # the bar's motion ratio: its arm's turn per mm of this wheel's bump
                    arm = tw.get(f"arm:{bar.name}")
                    if arm is not None:
                        dz = tw["bump"].velocity_of(self.wheel_states[w.name].centre_mm)[2]
                        out[f"{p}{bar.name}.motion_ratio_deg_per_mm"] = float(
                            np.degrees(arm.omega @ bar.axis) / dz) if dz else float("nan")
            if m.left_right_wheels is not None:
                Lw, Rw = m.left_right_wheels
                cps = [self.wheel_states[w.name].contact_patch_mm for w in (Lw, Rw)]
                vs = [twists[w.name]["bump"].velocity_of(c) for w, c in zip((Lw, Rw), cps)]
                rc = axle_roll_centre(cps[0], vs[0], cps[1], vs[1])
                ground = 0.5 * (cps[0][2] + cps[1][2])  # the height above the ground the contact patches stand on
                out["axle_roll_centre_height_mm"], out["axle_roll_centre_y_mm"] = (
                    (float(np.clip(rc[1] - ground, -1e6, 1e6)), float(np.clip(rc[0], -1e6, 1e6))) if rc else (1e6, 0.0))
        except np.linalg.LinAlgError:
            out = {}
            for w in m.wheels:
                p = m.channel_prefix(w)
                out.update({p + k: v for k, v in nan_metrics(m).items()})
                out.update({f"{p}{bar.name}.motion_ratio_deg_per_mm": float("nan") for bar in m.anti_roll_bars})
            if m.left_right_wheels is not None:
                out["axle_roll_centre_height_mm"] = out["axle_roll_centre_y_mm"] = float("nan")
        return out



def solve(model, load, start: Equilibrium | None = None, options: SolverOptions = DEFAULT_OPTIONS,
          friction_state=None) -> SolveResult:
    """Solve ``model`` under ``load`` (a :class:`~virtual_kc.solver.loads.LoadCase`) by Newton-Raphson
    with load stepping, warm-started from ``start`` (:func:`virtual_kc.solver.newton.solve`; a model
    with friction elements from ``friction_state``, else ``start``'s committed state), and return the
    :class:`SolveResult` with its K&C channels."""
    return solve_equilibrium(model, load, start=start, options=options, result_type=SolveResult,
                             friction_state=friction_state)


__all__ = ["SolveResult", "solve"]
