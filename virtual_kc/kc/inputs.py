"""The inputs a test sequence can set (:data:`INPUTS`, units in every name) and the names of
wheel-addressed inputs (``front_left.Fy_N``): what sequences, gradients, the live rig and measured
tests share."""
from __future__ import annotations

import difflib
from dataclasses import dataclass
from types import MappingProxyType


@dataclass(frozen=True)
class InputSpec:
    """One input a sequence may set: its kind, where it acts, its limit and its default."""

    name: str
    kind: str  # "force" | "moment" | "rack" | "steer" | "steer_torque" | "travel" | "preload"
    axis: int  # 0, 1, 2 for force and moment components, else -1
    at: str  # "load_at" (the phase's load point) or "centre" (always the wheel centre)
    max_abs: float
    default: float
    meaning: str


def _forces():
    out = []
    for i, c in enumerate("xyz"):
        out.append(InputSpec(f"F{c}_N", "force", i, "load_at", 1e6, 0.0,
                             f"force along {c.upper()} (N) at the phase's load point (load_at, default the "
                             "contact patch); directions fixed in the vehicle frame"))
    for i, c in enumerate("xyz"):
        out.append(InputSpec(f"F{c}_wc_N", "force", i, "centre", 1e6, 0.0,
                             f"force along {c.upper()} (N) at the wheel centre"))
    for i, c in enumerate("xyz"):
        out.append(InputSpec(f"M{c}_Nm", "moment", i, "load_at", 1e5, 0.0,
                             f"moment about {c.upper()} (N*m; converted to N*mm for the solver)"))
    return out


INPUTS = MappingProxyType({s.name: s for s in _forces() + [
    InputSpec("rack_mm", "rack", -1, "", 500.0, 0.0, "rack travel along the model's rack axis (mm); with a "
              "steering system the commanded travel (pinion turn times c-factor / 360)"),
    InputSpec("swa_deg", "steer", -1, "", 1800.0, 0.0, "steering-wheel angle, the wheel held (deg, positive "
              "drives the rack along +rack axis; a model with a steering system, docs/steering.md)"),
    InputSpec("swt_Nm", "steer_torque", -1, "", 200.0, 0.0, "steering-wheel torque, the wheel free (N*m, in the "
              "sense of a positive steering-wheel angle): a sequence that sets it runs in the rig's free-wheel mode"),
    InputSpec("wheel_travel_mm", "travel", -1, "", 1000.0, 0.0,
              "vertical contact-patch displacement held by a stiff wheel pad (mm, displacement control; "
              "the pad force is the channel pad_force_N)"),
    InputSpec("preload_factor", "preload", -1, "", 10.0, 1.0, "fraction of the spring preloads applied (1 = as designed)"),
]})
"""The inputs a sequence can set, by name (units in every name)."""

WHEEL_INPUT_KINDS = ("force", "moment", "travel")
"""Inputs that act on a wheel: unprefixed they act on every wheel of the model (the same value in
the vehicle frame), ``<wheel>.<input>`` on one wheel by name (``front_left.Fy_N``) and
``left.<input>`` / ``right.<input>`` on the wheels of that side. A wheel gets the sum of the
unprefixed value and every prefixed one that addresses it. ``rack_mm``, ``swa_deg`` and
``preload_factor`` act on the whole model."""


def split_input(name: str) -> tuple:
    """``(prefix, base input)`` of an input name: ``("", "Fy_N")``, ``("front_left", "Fy_N")``."""
    if "." in name:
        pre, base = name.split(".", 1)
        return pre, base
    return "", name


def input_spec(name: str) -> InputSpec | None:
    """The :class:`InputSpec` of an input, prefixed (``left.Fy_N``) or not; None if it is none."""
    pre, base = split_input(name)
    spec = INPUTS.get(base)
    if spec is None or (pre and (spec.kind not in WHEEL_INPUT_KINDS or not pre.isidentifier())):
        return None
    return spec


def input_order(used) -> tuple:
    """Canonical order: the INPUTS order; each wheel-addressed input after its unprefixed one."""
    out = []
    for n in INPUTS:
        if n in used:
            out.append(n)
        out.extend(sorted(u for u in used if "." in u and split_input(u)[1] == n))
    return tuple(out)


def did_you_mean(name, choices) -> str:
    """`` (did you mean 'X'?)`` for a misspelt input or other name of a sequence, or "": the
    closest by :func:`difflib.get_close_matches`, else a choice it lacks only the unit suffix of
    (``Fy`` -> ``Fy_N``), else one that differs only in case."""
    hint = difflib.get_close_matches(str(name), list(choices), n=1, cutoff=0.5)
    if not hint:
        low = {c.lower(): c for c in choices}
        for c in choices:  # "Fy" -> "Fy_N": a missing unit suffix
            if c.lower().startswith(str(name).lower() + "_"):
                hint = [c]
                break
        if not hint and str(name).lower() in low:
            hint = [low[str(name).lower()]]
    return f" (did you mean {hint[0]!r}?)" if hint else ""


__all__ = ["InputSpec", "INPUTS", "WHEEL_INPUT_KINDS", "split_input", "input_spec", "input_order", "did_you_mean"]
