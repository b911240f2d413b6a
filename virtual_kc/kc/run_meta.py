"""A run's metadata (summary.json's `meta`, the recordings' setup): the model, the sequence and its phases, the gradients it resolves, the static load, the design geometry, the axle's compliance matrix and its anti-roll bars' ideal rates."""
from __future__ import annotations

import math
from ..analysis.breakdown import breakdown_meta
from .loops import loop_specs
from .rows import COMPLIANCE_COLS, COMPLIANCE_ROWS, clean_json, is_infinite
from ..solver.friction import layout_of



def run_meta(model, sequence, *, run_dir=None, on_failure="stop", started=None, notes=(), options=None) -> dict:
    """The run metadata (JSON-ready) that, with the rows, determines ``summary.json``.

    Fixed when the run starts, so a recorder can store it next to the rows. ``model`` is the
    base model (before sequence parameters), ``sequence`` a loaded Sequence.
    """
    from .. import __version__
    from ..analysis.ackermann import ackermann_meta
    from .gradients import resolve_all
    side = model.side_sign
    phases = []
    for ph in sequence.phases:
        phases.append({"name": ph.name, "swept": list(ph.swept_inputs), "for_each": [n for n, _ in ph.for_each],
                       "explicit": not ph.sweeps, "up_down": ph.up_down, "from_rest": ph.from_rest,
                       "description": ph.description})
    meta = {
        "sequence": {"name": sequence.name, "file": sequence.file, "description": sequence.description,
                     "expect": sequence.expect, "inputs": list(sequence.inputs), "phases": phases,
                     "base": {n: sequence.base_value(n) for n in sequence.inputs},
                     "parameters": {p.name: {"kind": p.kind, **{k: (list(v) if isinstance(v, tuple) else v)
                                                               for k, v in p.options.items()}}
                                    for p in sequence.parameters.values()},
                     **({"overrides": [{"name": n, "value": v} for n, v in sequence.overrides]}
                        if getattr(sequence, "overrides", ()) else {})},
        "model": {"name": model.name, "file": model.file, "side": model.side, "side_sign": side,
                  "n_unknowns": int(model.n_unknowns), "design_geometry": _design_geometry(model),
                  **({"wheels": [{"name": w.name, "side": w.side} for w in model.wheels],
                      "anti_roll_bars": [b.name for b in model.anti_roll_bars]} if model.is_axle else {}),
                  **({"beams": [{"name": b.name, "connects": [b.side_a, b.side_b], "length_mm": b.length_mm,
                                 "segments": list(b.segments)} for b in model.beams]} if model.beams else {}),
                  **({"ackermann": ack} if (ack := ackermann_meta(model, sequence)) else {}),
                  **({"axle_compliance_design": _axle_compliance(model)} if model.is_axle else {}),
                  **({"breakdown_design": bd} if (bd := breakdown_meta(
                      model, [r.name for r in sequence.reports],
                      sequence.base_value("preload_factor") if "preload_factor" in sequence.inputs else 1.0)) else {}),
                  **({"anti_roll_bars_ideal": _bars_ideal(model)}
                     if model.anti_roll_bars and any(r.name == "bar_roll_stiffness" for r in sequence.reports)
                     else {}),
                  **({"steering": _steering_meta(model)} if getattr(model, "steering", None) is not None else {})},
        "run": {"dir": str(run_dir) if run_dir is not None else None, "started": started,
                "on_failure": on_failure, "virtual_kc": __version__, "solver_options": options or {}},
        **({"static_load": sl} if (sl := static_load_meta(model, sequence)) else {}),
        "planned_steps": sequence.n_steps,
        "on_failure": on_failure,
        "gradients": [g for r in sequence.reports for g in resolve_all(r, sequence, model)],
        "notes": list(notes),
    }
    loops = _loops_meta(model, sequence, meta["gradients"])
    if loops:
        meta["loops"] = loops
    return clean_json(meta)


def _steering_meta(model) -> dict:
    """A steering system's values (docs/steering.md) and its kinematic figures on centre: the
    axle's mean road-wheel steer per mm of rack travel (analysis.steering.rack_steer_gain) and the
    overall ratio it gives with the pinion, (360 / c) / G."""
    from ..analysis.result import solve
    from ..analysis.steering import rack_steer_gain
    st = model.steering
    G = rack_steer_gain(model, solve) if model.left_right_wheels is not None else float("nan")
    return {"c_factor_mm_per_rev": st.c_mm_per_rev, "torsion_bar_Nm_per_deg": st.torsion_bar_Nmm_per_deg / 1000.0,
            "column_Nm_per_deg": None if math.isinf(st.column_Nmm_per_deg) else st.column_Nmm_per_deg / 1000.0,
            "series_Nm_per_deg": st.series_Nmm_per_deg / 1000.0, "gear_rate_N_per_mm": st.gear_rate_N_per_mm,
            "assist": st.boost is not None, "rack_steer_gain_deg_per_mm": G,
            "kinematic_ratio": st.swa_per_mm() / G if G else float("nan")}


def _loops_meta(model, sequence, gradient_specs) -> list:
    """The hysteresis loops of a model with friction elements on a sequence that goes up and
    down (:mod:`.loops`); none for a model without friction (its branches coincide)."""
    if layout_of(model) is None:
        return []
    return loop_specs(gradient_specs, sequence)


def static_load_meta(model, sequence):
    """What the summary needs to say which static wheel load a force-controlled run held and how
    far its static step stands from design height (None when the sequence holds no ``Fz_N`` in
    its base, or imposes wheel travel): the base ``Fz_N`` inputs, where they came from (the
    sequence, ``--set``, or ``design``), the base state that identifies the static step, and each
    wheel's ``dZ_mm`` column."""
    from .inputs import split_input
    from .trim import OPTION, RIDE_HEIGHT_LIMIT_MM
    loads = {n: float(v) for n, v in sequence.base.items() if split_input(n)[1] == "Fz_N"}
    if not loads or sequence.displacement_control:
        return None
    overridden = {n for n, _ in getattr(sequence, "overrides", ())}
    design = getattr(sequence, "design_loads", None)
    source = "design" if design else ("--set" if overridden & set(loads) else "sequence")
    return {"Fz_N": loads, "source": source,
            **({"design_loads_N": dict(design)} if design else {}),
            "base": {n: sequence.base_value(n) for n in sequence.inputs},
            "wheels": [{"name": w.name if model.is_axle else "the wheel", "column": model.channel_prefix(w) + "dZ_mm"}
                       for w in model.wheels],
            "limit_mm": RIDE_HEIGHT_LIMIT_MM, "option": OPTION}


def _bars_ideal(model):
    """Each anti-roll bar's ideal share of the roll stiffness: its rate times the square of its
    twist per degree of roll on a rigid variant of the axle (every bushing of the corners 1000 times
    stiffer in translation, the bar's joints rigid): what the bar would give at the wheels with
    nothing in series with it. ``{bar: {rate_Nm_per_deg, twist_per_roll_ideal,
    ideal_roll_stiffness_Nm_per_deg}}``; the report sets the fitted share against it."""
    try:
        from ..analysis.result import solve
        from ..solver import LoadCase
        rigid = model
        for g in model.bushing_groups():
            if g != "anti_roll_bar":
                rigid = rigid.with_bushing_scale(1e3, g, directions=("x", "y", "z"))
        res = []
        for s in (1.0, -1.0):
            r = solve(rigid, LoadCase(wheel_travel_mm={w.name: 0.5 * s * w.side_sign for w in model.wheels},
                                      preload_factor=0.0))
            if not r.converged or "roll_angle_deg" not in r.channels:
                return None
            res.append(r.channels)
    except (ImportError, ValueError):
        return None
    dphi = res[0]["roll_angle_deg"] - res[1]["roll_angle_deg"]
    out = {}
    for bar in model.anti_roll_bars:
        ratio = (res[0][f"{bar.name}.twist_deg"] - res[1][f"{bar.name}.twist_deg"]) / dphi
        k = bar.rate_Nmm_per_deg / 1000.0
        out[bar.name] = {"rate_Nm_per_deg": k, "twist_per_roll_ideal": ratio,
                         "ideal_roll_stiffness_Nm_per_deg": k * ratio * ratio}
    return out


def _axle_compliance(model):
    """The axle's wheel-centre compliance matrix at the design position (nothing applied, no
    preload: the linear model's), every wheel's 6 rows and columns plus the rack column, as
    Adams/Car reports it: ``{"rows": [...], "columns": [...], "values": [[...]]}`` (mm and deg per
    N, N*mm and mm; see :mod:`virtual_kc.analysis.compliance`), or None when it cannot be computed."""
    try:
        from ..analysis.result import solve
        from ..solver import LoadCase
        from ..analysis.compliance import wheel_compliance_matrix
        r = solve(model, LoadCase.zero())
        C = wheel_compliance_matrix(r, rack=True)
    except (ImportError, ValueError):  # numpy.linalg.LinAlgError is a ValueError
        return None
    rows = [f"{w.name}.{q}" for w in model.wheels for q in COMPLIANCE_ROWS]
    cols = [f"{w.name}.{c}" for w in model.wheels for c in COMPLIANCE_COLS] + ["rack_mm"]
    return {"rows": rows, "columns": cols, "values": [[float(v) for v in row] for row in C]}


def _design_geometry(model):
    """The geometry metrics at the design position (virtual_kc.analysis.metrics), or None if unavailable."""
    try:
        from ..analysis.metrics import (DISPLACEMENT_CHANNELS, design_metrics, kinematic_design_metrics,
                                        steering_axis_source)
        values, axes = {}, []
        for w in model.wheels:  # an axle: every wheel's, with its channel prefix
            p = model.channel_prefix(w)
            values.update({p + k: v for k, v in design_metrics(model, wheel=w, side_sign=w.side_sign).items()
                           if k not in DISPLACEMENT_CHANNELS})
            axes.append(p.rstrip(".") + ": " + steering_axis_source(model, w) if p else steering_axis_source(model, w))
            if w.spin_axis is not None:  # a declared spin axis: its static angles (ISO 8855)
                values[p + "static_camber_deg"], values[p + "static_toe_deg"] = w.static_angles_deg
    except (ImportError, ValueError, KeyError):  # numpy.linalg.LinAlgError is a ValueError
        return None
    out = {"steering_axis": "; ".join(axes)}
    out["values"], infinite = _finite_or_null(values)
    if infinite:
        out["infinite"] = infinite  # {name: "+" or "-"}: the value is (plus or minus) infinity
    # the instant centres with rigid links (analysis.metrics.kinematic_model): the hand construction's
    try:
        kinematic = {model.channel_prefix(w) + k: v for w in model.wheels
                     for k, v in kinematic_design_metrics(model, wheel=w, side_sign=w.side_sign).items()}
    except ValueError:  # a singular rigid-link tangent: the values above stand without them
        kinematic = None
    if kinematic is not None:
        out["kinematic"], kin_inf = _finite_or_null(kinematic)
        if kin_inf:
            out["kinematic_infinite"] = kin_inf
    if any(w.spin_axis is not None for w in model.wheels):
        out["spin_axis"] = "; ".join((f"{w.name}: " if model.is_axle else "") + spin_axis_source(w) for w in model.wheels)
    return out


def _finite_or_null(values: dict) -> tuple:
    """(values with the infinite ones None, {name: "+" or "-"} of those): the files for people say
    infinite where the step stream carries the +-1 km stand-in (rows.is_infinite)."""
    infinite = {k: ("+" if v > 0 else "-") for k, v in values.items() if is_infinite(k, v)}
    return {k: (None if k in infinite else v) for k, v in values.items()}, infinite


def spin_axis_source(wheel) -> str:
    """How a wheel's angle channels get its spin axis: the declared axis (by hardpoint or by
    static angles) or the carrier's design Y axis."""
    if wheel.spin_axis is None:
        return "the carrier's design Y axis (no spin axis declared)"
    camber, toe = wheel.static_angles_deg
    how = f"through {wheel.spin_axis_point}" if wheel.spin_axis_point else "from static_camber_deg, static_toe_deg"
    return f"declared {how}: static camber {camber:.4g} deg, static toe {toe:.4g} deg (ISO 8855)"


__all__ = ["run_meta", "static_load_meta", "spin_axis_source"]
