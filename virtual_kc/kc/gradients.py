"""K&C gradients as physical rigs (ABD SPMM, MTS) report them: least-squares slopes over a window.

Each gradient is the slope of a straight line fitted by least squares to the converged steps of a
run whose driving input lies within ``window`` of its base value (and whose other inputs are at
their base values), reported with the fit's R², its number of points and the window. The fits
are computed from the CSV rows (:func:`fit_all`), so ``summary.json`` can be rebuilt from any log
that carries the rows.

Sign conventions (the same on a left and a right wheel, i.e. mirrored where the vehicle frame is
not; the wheel channels are already mirrored, see :mod:`virtual_kc.solver.result`):

- toe ``dToe_deg``: positive toe-in; camber ``dCamber_deg``: positive top outward; track
  ``dTrack_mm``: positive outward (the wheel centre's lateral displacement, outward).
- lateral force: positive **outward** (``+Fy`` on a left wheel, ``-Fy`` on a right wheel). The
  cornering force on the outer wheel is inward, so a positive lateral steer (toe-in per outward
  kN) means the outer front wheel toes out in a turn: compliance understeer on a front axle.
- longitudinal force: positive forward (traction). **Brake steer is per kN of braking force**
  (``-Fx`` at the contact patch, positive braking), traction steer per kN of traction force
  (``+Fx`` at the wheel centre), as rigs quote them; toe-in positive in both.
- aligning torque: the moment about Z in the toe-out sense of the wheel (``+Mz`` on a left wheel,
  ``-Mz`` on a right one); the reported compliance steer is the steer angle **in the direction of
  the moment** per 100 N*m, so it is positive for a compliant suspension (``-dToe`` per moment).
- rack travel: positive towards the wheel's side (``+Y`` on a left wheel); toe per rack travel is
  the toe-in change per mm of that travel.
- vertical gradients use the wheel-centre vertical displacement ``dZ_mm`` (positive up, bump)
  as abscissa, as rigs do, in a displacement-controlled (``wheel_travel_mm``) sweep: bump steer
  (toe-in per m of bump), camber gain (camber per m of bump; negative = the wheel gains negative
  camber in bump), wheel recession (**rearward** wheel-centre motion per m of bump, ``-dX``),
  track change (outward per m of bump) and wheel rate (``d pad_force_N / d dZ_mm``, N/mm).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, replace
from types import MappingProxyType

from ..analysis.line_fit import linear_fit
from . import axle_figures
from .inputs import split_input


@dataclass(frozen=True)
class GradientRequest:
    """A gradient the sequence reports (see :mod:`virtual_kc.kc.gradients`)."""

    name: str  # catalogue name, e.g. "lateral_steer"
    key: str  # name in summary.json, with its unit, e.g. "lateral_steer_deg_per_kN"
    input: str  # the swept input that drives it (its fit window is on this input)
    window: float  # half width of the fit window around the base value of ``input``
    by: tuple = ()  # inputs or parameters to group by (one fit per distinct value)


@dataclass(frozen=True)
class GradientDef:
    """One gradient: slope of ``channel_sign * channel`` against the regressor, times ``scale``."""

    name: str
    key: str  # with its unit, the name in summary.json
    unit: str
    channel: str
    channel_sign: float
    inputs: tuple  # driving inputs accepted, the first is the default
    regressor: str  # "input" (the driving input itself) or a channel name such as "dZ_mm"
    regressor_sign: str  # "+", "-" or "side" (times the model's side sign: outward positive)
    scale: float  # slope in channel unit per regressor unit -> ``unit``
    window: float  # default half width of the fit window, in the driving input's unit
    definition: str
    scope: str = "wheel"  # "wheel" (per wheel on an axle), "axle" (one per axle), "bar" (per anti-roll bar),
    # "pair" (one per axle of a left and a right wheel, a weighted sum of both wheels' channels: kc.axle_figures)
    # or "steering" (as "pair", only on a model with a steering system; terms where kc.axle_figures has them)
    times: str = ""  # a second channel: the value is the product of both slopes (see bar_roll_stiffness)


def _g(name, unit, channel, cs, inputs, regressor, rs, scale, window, definition, scope="wheel", times=""):
    key = name + "_" + unit.replace("/", "_per_").replace(" ", "").replace("*", "")
    return GradientDef(name, key, unit, channel, cs, tuple(inputs), regressor, rs, scale, window, definition, scope,
                       times)


CATALOGUE = MappingProxyType({g.name: g for g in (
    _g("lateral_steer", "deg/kN", "dToe_deg", 1, ("Fy_N", "Fy_wc_N"), "input", "side", 1000.0, 1000.0,
       "toe-in change per kN of outward lateral force (positive = the outer wheel toes out in a turn)"),
    _g("lateral_camber", "deg/kN", "dCamber_deg", 1, ("Fy_N", "Fy_wc_N"), "input", "side", 1000.0, 1000.0,
       "camber change (top outward positive) per kN of outward lateral force"),
    _g("lateral_compliance", "mm/kN", "dTrack_mm", 1, ("Fy_N", "Fy_wc_N"), "input", "side", 1000.0, 1000.0,
       "outward wheel-centre displacement per kN of outward lateral force"),
    _g("longitudinal_compliance", "mm/kN", "dX_mm", 1, ("Fx_N", "Fx_wc_N"), "input", "+", 1000.0, 1000.0,
       "forward wheel-centre displacement per kN of forward longitudinal force"),
    _g("longitudinal_camber", "deg/kN", "dCamber_deg", 1, ("Fx_N", "Fx_wc_N"), "input", "+", 1000.0, 1000.0,
       "camber change (top outward positive) per kN of forward longitudinal force"),
    _g("longitudinal_track", "mm/kN", "dTrack_mm", 1, ("Fx_N", "Fx_wc_N"), "input", "+", 1000.0, 1000.0,
       "outward wheel-centre displacement (track change) per kN of forward longitudinal force"),
    _g("brake_steer", "deg/kN", "dToe_deg", 1, ("Fx_N",), "input", "-", 1000.0, 1000.0,
       "toe-in change per kN of braking force at the contact patch (braking force = -Fx)"),
    _g("traction_steer", "deg/kN", "dToe_deg", 1, ("Fx_wc_N",), "input", "+", 1000.0, 1000.0,
       "toe-in change per kN of traction force at the wheel centre (+Fx)"),
    _g("aligning_torque_steer", "deg/100 N*m", "dToe_deg", -1, ("Mz_Nm",), "input", "side", 100.0, 100.0,
       "steer angle in the direction of the applied moment about Z (toe-out sense) per 100 N*m"),
    _g("toe_per_rack", "deg/mm", "dToe_deg", 1, ("rack_mm",), "input", "side", 1.0, 5.0,
       "toe-in change per mm of rack travel towards the wheel's side"),
    _g("bump_steer", "deg/m", "dToe_deg", 1, ("wheel_travel_mm",), "dZ_mm", "+", 1000.0, 20.0,
       "toe-in change per m of wheel-centre bump travel"),
    _g("camber_gain", "deg/m", "dCamber_deg", 1, ("wheel_travel_mm",), "dZ_mm", "+", 1000.0, 20.0,
       "camber change (top outward positive) per m of wheel-centre bump travel"),
    _g("wheel_recession", "mm/m", "dX_mm", -1, ("wheel_travel_mm",), "dZ_mm", "+", 1000.0, 20.0,
       "rearward wheel-centre displacement per m of bump travel"),
    _g("track_change", "mm/m", "dTrack_mm", 1, ("wheel_travel_mm",), "dZ_mm", "+", 1000.0, 20.0,
       "outward wheel-centre displacement per m of bump travel (one wheel, half the axle's track change)"),
    _g("wheel_rate", "N/mm", "pad_force_N", 1, ("wheel_travel_mm",), "dZ_mm", "+", 1.0, 20.0,
       "vertical wheel-pad force per mm of wheel-centre bump travel"),
    _g("ride_rate", "N/mm", "pad_force_N", 1, ("wheel_travel_mm",), "input", "+", 1.0, 20.0,
       "vertical pad force per mm of pad travel: the wheel rate in series with the tyre's vertical rate "
       "(wheel.tyre; without one, the rig pad's 1e6 N/mm)"),
    # an axle of a left and a right wheel, in roll (opposed wheel travel)
    _g("roll_stiffness", "N*m/deg", "roll_moment_Nm", 1, ("wheel_travel_mm",), "roll_angle_deg", "+", 1.0, 20.0,
       "roll moment the wheel pads put into the body per deg of roll angle (axle)", "axle"),
    _g("bar_roll_stiffness", "N*m/deg", "{bar}.torque_Nm", 1, ("wheel_travel_mm",), "roll_angle_deg", "+",
       1.0, 20.0, "the anti-roll bar's share of roll_stiffness: d torque / d roll times d twist / d roll "
       "(its term of the roll stiffness's elastic energy, k_bar,eff (d twist / d roll)^2)", "bar", "{bar}.twist_deg"),
    _g("roll_steer", "deg/deg", "dToe_deg", 1, ("wheel_travel_mm",), "roll_angle_deg", "+", 1.0, 20.0,
       "toe-in change per deg of roll angle (positive roll: right side down)"),
    _g("roll_camber", "deg/deg", "dCamber_deg", 1, ("wheel_travel_mm",), "roll_angle_deg", "+", 1.0, 20.0,
       "camber change (top outward positive) per deg of roll angle (positive roll: right side down)"),
    # the axle's own figures, for an axle of a left and a right wheel: a weighted sum of both wheels'
    # channels (virtual_kc.kc.axle_figures: the terms, the signs, front or rear)
    _g("axle_roll_steer", "deg/deg", "dSteer_deg", 1, ("wheel_travel_mm",), "roll_angle_deg", "+", 1.0, 20.0,
       "the axle's mean road-wheel steer angle (ISO 8855) per deg of roll, understeer positive "
       "(-mean dSteer on a front axle, +mean dSteer on a rear one)", "pair"),
    _g("axle_lateral_steer", "deg/kN", "dSteer_deg", 1, ("Fy_N",), "input", "+", 1000.0, 1000.0,
       "the axle's mean road-wheel steer angle (ISO 8855) per kN of lateral force (+Y) at each contact "
       "patch, parallel, understeer positive (-mean dSteer on a front axle, +mean dSteer on a rear one)", "pair"),
    _g("axle_roll_camber_body", "deg/deg", "dCamber_deg", 1, ("wheel_travel_mm",), "roll_angle_deg", "+", 1.0,
       20.0, "the wheels' mean lean relative to the body per deg of roll, positive in the sense of the roll "
       "(0.5 (dCamber_right - dCamber_left))", "pair"),
    _g("axle_roll_camber_ground", "deg/deg", "dCamber_deg", 1, ("wheel_travel_mm",), "roll_angle_deg", "+", 1.0,
       20.0, "the wheels' mean lean relative to the ground per deg of roll, positive in the sense of the roll "
       "(axle_roll_camber_body + 1: 0 upright on the ground, 1 leaning with the body)", "pair"),
    _g("axle_roll_track_change", "mm/deg", "dTrack_cp_mm", 1, ("wheel_travel_mm",), "roll_angle_deg", "+", 1.0,
       20.0, "lateral contact-patch motion per deg of roll, outward at the wheel in bump "
       "(0.5 (dTrack_cp_right - dTrack_cp_left))", "pair"),
    # a steering system's figures (docs/steering.md), on an axle of a left and a right wheel with a
    # steering: block, the steering wheel held; parallel loads only (unprefixed inputs)
    _g("steering_ratio", "deg/deg", "steering.wheel_angle_deg", 1, ("swa_deg", "rack_mm"),
       "steering.road_wheel_angle_deg", "+", 1.0, 30.0,
       "overall steering ratio on centre: steering-wheel angle per deg of the axle's mean road-wheel steer "
       "angle (ISO 8855), the wheel held", "steering"),
    _g("steering_compliance", "deg/100 N*m", "dSteer_deg", 1, ("Mz_Nm",), "input", "+", 100.0, 100.0,
       "the axle's mean road-wheel steer angle (ISO 8855, positive left) per 100 N*m of aligning torque "
       "(+Mz) at each contact patch, parallel, the steering wheel held", "steering"),
    _g("steering_lateral_steer", "deg/kN", "steering.rack_steer_deg", 1, ("Fy_N",), "input", "+", 1000.0, 1000.0,
       "the steering system's share of axle_lateral_steer: the mean road-wheel steer its rack travel "
       "explains per kN of parallel lateral force (+Y), understeer positive; zero in opposed loading",
       "steering"),
    _g("rack_lateral_compliance", "mm/kN", "steering.rack_travel_mm", 1, ("Fy_N",), "input", "+", 1000.0,
       1000.0, "rack travel relative to the chassis (along +rack axis) per kN of parallel lateral force (+Y) at "
       "each contact patch, the steering wheel held", "steering"),
    # geometry metrics (virtual_kc.analysis.metrics) and the contact-patch and steer-angle habits of rigs
    _g("steering_gain", "deg/mm", "dSteer_deg", 1, ("rack_mm",), "input", "+", 1.0, 5.0,
       "road-wheel steer angle (ISO 8855, positive to the left) per mm of rack travel (+Y)"),
    _g("track_change_cp", "mm/m", "dTrack_cp_mm", 1, ("wheel_travel_mm",), "dZ_mm", "+", 1000.0, 20.0,
       "outward contact-patch displacement (tread change) per m of wheel-centre bump travel"),
    _g("lateral_compliance_cp", "mm/kN", "dTrack_cp_mm", 1, ("Fy_N", "Fy_wc_N"), "input", "side", 1000.0, 1000.0,
       "outward contact-patch displacement per kN of outward lateral force"),
    _g("caster_change", "deg/m", "caster_deg", 1, ("wheel_travel_mm",), "dZ_mm", "+", 1000.0, 20.0,
       "caster angle change (top rearward positive) per m of wheel-centre bump travel"),
    _g("kingpin_inclination_change", "deg/m", "kingpin_inclination_deg", 1, ("wheel_travel_mm",), "dZ_mm", "+",
       1000.0, 20.0, "kingpin inclination change (top inboard positive) per m of wheel-centre bump travel"),
    _g("roll_centre_migration", "mm/m", "roll_centre_height_mm", 1, ("wheel_travel_mm",), "dZ_mm", "+", 1000.0, 20.0,
       "kinematic roll centre height change per m of wheel-centre bump travel (mirror-symmetric axle)"),
    _g("scrub_change", "mm/kN", "scrub_radius_mm", 1, ("Fy_N", "Fy_wc_N"), "input", "side", 1000.0, 1000.0,
       "scrub radius change (axis meeting the ground inboard of the patch positive) per kN of outward lateral force"),
)})
"""Every gradient a sequence can report, by name."""

BY_KEY = MappingProxyType({g.key: g for g in CATALOGUE.values()})

_UNITS = {"Fx_N": "N", "Fy_N": "N", "Fz_N": "N", "Fx_wc_N": "N", "Fy_wc_N": "N", "Fz_wc_N": "N",
          "Mx_Nm": "N*m", "My_Nm": "N*m", "Mz_Nm": "N*m", "rack_mm": "mm", "swa_deg": "deg", "wheel_travel_mm": "mm"}


def lookup(name: str) -> GradientDef:
    """A gradient by its name (``lateral_steer``) or key (``lateral_steer_deg_per_kN``)."""
    if name in CATALOGUE:
        return CATALOGUE[name]
    if name in BY_KEY:
        return BY_KEY[name]
    raise KeyError(name)


# ------------------------------------------------------------------------------------------------
# Sequence side: what a sequence asks for
# ------------------------------------------------------------------------------------------------
def _varied_inputs(seq) -> list:
    names = []
    for ph in seq.phases:
        for n in list(ph.swept_inputs) + [n for n, _ in ph.for_each]:
            if n not in names:
                names.append(n)
    return names


def parse_request(fld, seq):
    """One entry of ``reports:``: a gradient name, or ``{name, window, input, by}``."""
    if isinstance(fld.value, str):
        name_f, opts = fld, None
    else:
        fld.mapping("a gradient name or {name, window, input, by}")
        fld.check_keys(("name", "window", "input", "by"), ("name",))
        name_f, opts = fld.get("name"), fld
    name = name_f.text("a gradient name")
    try:
        g = lookup(name)
    except KeyError:
        choices = list(CATALOGUE)
        hint = difflib.get_close_matches(name, choices + list(BY_KEY), n=1, cutoff=0.5)
        raise name_f.error(f"the unknown gradient {name!r}",
                           "one of " + ", ".join(choices) + (f" (did you mean {hint[0]!r}?)" if hint else "")) from None
    varied = _varied_inputs(seq)
    if opts is not None and opts.has("input"):
        inp_f = opts.get("input")
        inp = inp_f.text("a driving input", choices=g.inputs)
        if inp not in varied:
            raise inp_f.error(f"the input {inp!r}, which no phase sweeps",
                              f"an input a phase sweeps (the sequence sweeps {', '.join(varied) or 'nothing'})")
    else:
        cands = [n for i in g.inputs for n in varied if split_input(n)[1] == i]  # wheel-addressed too
        if not cands:
            raise name_f.error(f"the gradient {g.name!r} in a sequence that does not sweep "
                               + " or ".join(g.inputs),
                               f"a phase that sweeps {' or '.join(g.inputs)} (this one sweeps "
                               f"{', '.join(varied) or 'nothing'})")
        inp = cands[0]
    window = g.window
    by = ()
    if opts is not None:
        if opts.has("window"):
            window = opts.get("window").number(f"a positive half width of the fit window in "
                                               f"{_UNITS[split_input(inp)[1]]}",
                                               positive=True, max_abs=1e7)
        if opts.has("by"):
            bf = opts.get("by")
            items = [bf] if isinstance(bf.value, str) else bf.list("an input or parameter name, or a list of them")
            names = []
            for it in items:
                n = it.text("an input or parameter of the sequence")
                if n not in seq.inputs or n == inp:
                    raise it.error(f"the name {n!r}", "an input or parameter the sequence varies, other than "
                                   f"{inp} ({', '.join(x for x in varied if x != inp)})")
                names.append(n)
            by = tuple(names)
    base = split_input(inp)[1]
    key = g.key if base == g.inputs[0] else f"{g.key}@{base}"
    return GradientRequest(g.name, key, inp, float(window), by)


def resolve_all(req, seq, model) -> list:
    """Every resolved gradient of a request on ``model``: one on a single corner (:func:`resolve`);
    on an axle one per wheel (``front_left.lateral_steer_deg_per_kN``, driven by the input that
    addresses that wheel), per anti-roll bar or one for the axle, as the gradient's scope says."""
    g = CATALOGUE[req.name]
    if not model.is_axle:
        return [resolve(req, seq, model.side_sign)] if g.scope == "wheel" else []
    family = [n for n in seq.inputs if split_input(n)[1] == split_input(req.input)[1]]
    out = []
    if g.scope == "wheel":
        for w in model.wheels:
            mine = [n for n in family if split_input(n)[0] and model.wheels_addressed(split_input(n)[0])
                    and w in model.wheels_addressed(split_input(n)[0])]
            inp = (mine or [n for n in family if not split_input(n)[0]] or [None])[0]
            if inp is None:
                continue
            p = model.channel_prefix(w)
            reg = None if g.regressor == "input" else (g.regressor if g.regressor.startswith("roll_")
                                                       else p + g.regressor)
            out.append(resolve(replace(req, input=inp, key=p + req.key), seq, w.side_sign, channel=p + g.channel,
                               regressor=reg, exclude=family))
    elif g.scope == "pair":  # an axle figure: a weighted sum of a left and a right wheel's channels
        if model.left_right_wheels is None or (g.regressor == "input" and split_input(req.input)[0]):
            return []  # not an axle of a left and a right wheel, or a wheel-addressed (opposed) input
        tl = axle_figures.terms(g.name, model)
        spec = resolve(req, seq, 1, channel=tl[0][0], exclude=family)
        spec["terms"] = tl
        spec["axle_position"] = axle_figures.axle_position(model)
        out.append(spec)
    elif g.scope == "steering":  # a steering system's figure: parallel loads on an axle with a steering: block
        if (getattr(model, "steering", None) is None or model.left_right_wheels is None
                or split_input(req.input)[0]):
            return []
        tl = axle_figures.terms(g.name, model)
        spec = resolve(req, seq, 1, channel=tl[0][0] if tl else None, exclude=family)
        if tl:
            spec["terms"] = tl
        spec["axle_position"] = axle_figures.axle_position(model)
        out.append(spec)
    else:
        names = [b.name for b in model.anti_roll_bars] if g.scope == "bar" else [""]
        for bar in names:
            key = f"{bar}.{req.key}" if bar else req.key
            spec = resolve(replace(req, key=key), seq, 1, channel=g.channel.format(bar=bar), exclude=family)
            if g.times:
                spec["times"] = g.times.format(bar=bar)
            out.append(spec)
    return out


def resolve(req, seq, side_sign: int, channel=None, regressor=None, exclude=()) -> dict:
    """The JSON-ready, self-contained definition of a requested gradient for one model side.

    ``channel`` / ``regressor``: the channel names on an axle (with the wheel's prefix);
    ``exclude``: inputs swept in lockstep with the driving one (not held at their base values)."""
    g = CATALOGUE[req.name]
    centre = seq.base_value(req.input)
    rs = {"+": 1.0, "-": -1.0, "side": float(side_sign)}[g.regressor_sign]
    fixed = ({} if getattr(seq, "measured", False) else
             {n: seq.base_value(n) for n in seq.inputs if n != req.input and n not in req.by and n not in exclude})
    return {
        "name": g.name, "key": req.key, "unit": g.unit, "definition": g.definition,
        "channel": channel or g.channel, "channel_sign": float(g.channel_sign),
        "input": req.input, "regressor": req.input if g.regressor == "input" else (regressor or g.regressor),
        "regressor_sign": rs if g.regressor == "input" else 1.0, "scale": g.scale,
        "window": {"input": req.input, "unit": _UNITS[split_input(req.input)[1]], "centre": centre,
                   "half_width": req.window, "from": centre - req.window, "to": centre + req.window},
        "fixed": fixed, "by": list(req.by),
    }


def _num(row, k):
    return float(row[k])


def _matches(row, fixed) -> bool:
    for n, v in fixed.items():
        if n not in row:
            continue
        x = float(row[n])
        if abs(x - v) > 1e-9 * max(1.0, abs(v)):
            return False
    return True


def fit_one(spec: dict, rows) -> dict:
    """Fit one resolved gradient (see :func:`resolve`) to CSV rows (dicts of strings)."""
    w = spec["window"]
    lo, hi = w["from"], w["to"]
    tol = 1e-9 * max(1.0, abs(w["half_width"]))
    sel = [r for r in rows if r.get("converged") == "true" and spec["channel"] in r and spec["regressor"] in r
           and (not spec.get("times") or spec["times"] in r) and all(t[0] in r for t in spec.get("terms", ()))
           and lo - tol <= float(r[spec["input"]]) <= hi + tol and _matches(r, spec["fixed"])]
    groups = {}
    for r in sel:
        key = tuple(float(r[b]) for b in spec["by"])
        groups.setdefault(key, []).append(r)
    # the sign factors and the scale with the names: value = scale * slope of (channel_sign * channel)
    # against (regressor_sign * regressor) over the window, other inputs at "fixed"; refit it from the rows
    out = {k: spec[k] for k in ("unit", "definition", "channel", "channel_sign", "input", "regressor",
                                "regressor_sign", "scale", "window", "fixed")}
    out.update({k: spec[k] for k in ("terms", "axle_position") if k in spec})
    results = []
    for key in sorted(groups) if groups else [()]:
        rs = groups.get(key, [])
        entry = {b: v for b, v in zip(spec["by"], key)}
        entry.update(_fit_rows(spec, rs))
        results.append(entry)
    if spec["by"]:
        out["by"] = list(spec["by"])
        out["groups"] = results
        vals = [e["value"] for e in results if e["value"] is not None]
        out["value"] = None
        out["range"] = [min(vals), max(vals)] if vals else None
        out["status"] = "ok" if vals and len(vals) == len(results) else "incomplete"
    else:
        out.update(results[0])
    return out


def _fit_rows(spec, rs) -> dict:
    x = [spec["regressor_sign"] * float(r[spec["regressor"]]) for r in rs]
    if spec.get("terms"):  # an axle figure: the weighted sum of its channels
        y = [spec["channel_sign"] * math.fsum(w * float(r[c]) for c, w in spec["terms"]) for r in rs]
    else:
        y = [spec["channel_sign"] * float(r[spec["channel"]]) for r in rs]
    res = {"n_points": len(rs), "value": None, "r2": None, "intercept": None,
           "x_range": [min(x), max(x)] if x else None}
    if not all(math.isfinite(v) for v in x + y):
        res["status"] = "non-finite values in the window"
        return res
    if len(set(x)) < 2:
        res["status"] = f"insufficient points in the window ({len(set(x))} distinct abscissae, need 2)"
        return res
    f = linear_fit(x, y)
    res.update(value=f["slope"] * spec["scale"], r2=f["r2"], intercept=f["intercept"], status="ok")
    if spec.get("times"):  # the product of two slopes against the same regressor
        y2 = [float(r[spec["times"]]) for r in rs]
        if not all(math.isfinite(v) for v in y2):
            res.update(value=None, status="non-finite values in the window")
            return res
        f2 = linear_fit(x, y2)
        res.update(value=res["value"] * f2["slope"], times_slope=f2["slope"], times_r2=f2["r2"])
    return res


def fit_all(specs, rows) -> dict:
    """Every resolved gradient fitted to the rows, keyed by gradient key."""
    return {s["key"]: fit_one(s, rows) for s in specs}


__all__ = ["GradientRequest", "CATALOGUE", "GradientDef", "lookup", "parse_request", "resolve", "resolve_all", "linear_fit", "fit_one", "fit_all"]

