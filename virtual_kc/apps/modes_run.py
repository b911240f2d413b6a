"""``virtual-kc modes``: natural frequencies and mode shapes at an equilibrium, written to a folder.

    virtual-kc modes --model M [--sequence S [--step LABEL] [--every-step]] [--out DIR] [--force]
                     [--wheel-load-N F] [--tyre-rate-N-per-mm K] [--modes N] [--no-rerun] [--no-report]

The equilibrium is the model under a static vertical wheel load at the contact patch (``--wheel-load-N``,
default 4709 N, the bundled sequences' static front-wheel load, with the spring preload), or the
step ``LABEL`` of a sequence (default its first step) solved the way ``virtual-kc run`` solves it
(each step warm-started from the previous one). ``--every-step`` computes the modes at every step
of the sequence and tracks them against the swept input.

Files: ``summary.json`` (frequencies, descriptions, energy fractions; per step with
``--every-step``), ``report.html`` (the table, a picture of each of the first modes, the
frequencies against the swept input), ``modes.rrd`` (each mode animated on its own timeline
``mode_<n>``, see :mod:`virtual_kc.sinks.rerun_modes`) and with ``--every-step`` ``modes.csv`` (one
row per step: the inputs and the frequencies).
"""
from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.modes import CARRIER_MEANING, require_masses, modes

STATIC_WHEEL_LOAD_N = 4709.0
FAR_TILT_deg = 15.0  # a carrier tilted (camber or side view) beyond this from design: not the design state
FAR_OFFSET_mm = 150.0  # a wheel centre moved beyond this from design
NONSYMMETRIC_SHIFT_LIMIT = 0.05  # the full non-symmetric K moves an eigenvalue by more than 5 %
MODE_FILES = ("summary.json", "report.html", "modes.rrd", "modes.csv")
ASSUMPTIONS = ("Small vibrations about the equilibrium (the tangent stiffness at the converged state, loads "
               "and preloads included); no damping; loads held as dead loads (value and direction); the wheel "
               "pad of a displacement-controlled step replaced by its force (wheel free, no tyre) unless a tyre "
               "rate is given; massless unknowns condensed statically (Guyan, exact for massless unknowns). "
               "Units: kg, mm, s (1 N/mm = 1000 kg/s^2).")


@dataclass
class ModesOutcome:
    out_dir: Path
    summary: dict
    modal: object  # ModalResult at the chosen equilibrium
    files: dict = field(default_factory=dict)
    exit_code: int = 0


def run_modes(model=None, sequence=None, *, step: str | None = None, every_step: bool = False, out_dir=None,
              force: bool = False, wheel_load_N: float = STATIC_WHEEL_LOAD_N, tyre_rate_N_per_mm=None,
              n_report: int = 6, rerun: bool = True, report: bool = True, runs_root="runs") -> ModesOutcome:
    """Modes at one equilibrium (or every step of a sequence) and the files; see the module docstring.

    Raises :class:`~virtual_kc.errors.ConfigError` (bad files, a model without masses) and
    ValueError (an unknown step label, a step that did not converge) before writing anything.
    """
    from ..model.loading import load_model
    from ..analysis.result import solve
    from ..solver import LoadCase
    from ..kc.runner import iter_results, resolve_model
    from ..kc.sequence_file import load_sequence

    seq = load_sequence(sequence) if sequence is not None else None
    if seq is None:
        if model is None:
            raise ValueError("give --model (or --sequence, whose model is used)")
        mdl = model if not isinstance(model, (str, Path)) else load_model(model)
    else:
        from ..kc.runner import resolve_design
        mdl = resolve_model(model, seq)
        seq.check_model(mdl)
        seq = resolve_design(seq, mdl)  # base Fz_N: design -> the model's wheel load at design height
    require_masses(mdl)
    if (step is not None or every_step) and seq is None:
        raise ValueError("--step and --every-step need --sequence")

    track = []
    chosen = None
    if seq is None:
        from ..solver.loads import wheel_load
        # the static load on every wheel (an axle's too), at the contact patches
        res = solve(mdl, LoadCase(loads=tuple(wheel_load(w, (0.0, 0.0, float(wheel_load_N))) for w in mdl.wheels)))
        where = {"label": "static", "phase": "", "inputs": {"Fz_N": float(wheel_load_N)}}
        if not res.converged:
            raise ValueError(f"the static equilibrium did not converge: {res.message}")
        chosen = (where, modes(res, tyre_rate_N_per_mm))
    else:
        labels = [s.label for s in seq.steps()]
        if step is not None and step not in labels:
            near = ", ".join(labels[:8]) + (" ..." if len(labels) > 8 else "")
            raise ValueError(f"no step {step!r} in sequence {seq.name!r}; its steps are {near}")
        want = step if step is not None else labels[0]
        for spec, res, _ in iter_results(mdl, seq, on_failure="continue"):
            where = {"label": spec.label, "phase": spec.phase, "inputs": dict(spec.inputs), "index": spec.index}
            if not res.converged:
                if spec.label == want:
                    raise ValueError(f"step {want!r} did not converge: {res.message}")
                if every_step:
                    track.append({**where, "converged": False})
                continue
            if every_step or spec.label == want:
                mr = modes(res, tyre_rate_N_per_mm)
                if spec.label == want:
                    chosen = (where, mr)
                if every_step:
                    track.append({**where, "converged": True, "frequencies_Hz": [float(f) for f in mr.frequencies_Hz],
                                  "descriptions": list(mr.descriptions[:n_report]),
                                  "carrier_modes_Hz": mr.carrier_modes_Hz(), "compute_ms": mr.compute_ms})
                elif chosen is not None:
                    break
    where, mr = chosen
    checks = equilibrium_checks(mr)
    from .run import prepare_run_dir, default_run_dir
    out = Path(out_dir) if out_dir is not None else default_run_dir(f"modes-{seq.name if seq else mdl.name}", runs_root)
    prepare_run_dir(out, force, files=MODE_FILES, dirs=())
    summary = {
        "kind": "modes", "assumptions": ASSUMPTIONS,
        "model": {"name": mdl.name, "file": mdl.file, "unknowns": mdl.n_unknowns},
        "sequence": None if seq is None else {"name": seq.name, "file": seq.file},
        "equilibrium": {**where, "channels": {k: v for k, v in mr.result.channels.items()},
                        "iterations": mr.result.iterations},
        "units": {"frequency": "Hz", "shapes": "mm/sqrt(kg) and rad/sqrt(kg) (mass-normalised)",
                  "mass": "kg, kg*mm^2", "stiffness": "N/mm, N*mm/rad"},
        "modes": mr.to_dict(),
        # what makes these modes untrustworthy (a state far from design, a divergent direction, a
        # large non-symmetric shift): n_warnings is 0 when there is nothing to say
        "checks": checks,
    }
    if every_step:
        summary["every_step"] = track
    files = {}
    from ..kc.rows import write_summary
    files["summary.json"] = write_summary(out / "summary.json", summary)
    if every_step:
        files["modes.csv"] = _write_csv(out / "modes.csv", track)
    if report:
        from ..report.modes_report import write_modes_report
        files["report.html"] = write_modes_report(out / "report.html", mr, summary, n_report=n_report,
                                                  track=track if every_step else None, sequence=seq)
    if rerun:
        from ..sinks.rerun_modes import write_modes_rrd
        files["modes.rrd"] = write_modes_rrd(out / "modes.rrd", mr, n_modes=max(n_report, 1))
    return ModesOutcome(out, summary, mr, files)


def equilibrium_checks(mr) -> dict:
    """The checks of a modal equilibrium: ``{"n_warnings", "warnings": [text], "max_tilt_deg",
    "max_wheel_centre_offset_mm", "negative_eigenvalues", "nonsymmetric_shift"}``. Flags a state
    far from design (a carrier tilted more than :data:`FAR_TILT_deg` in camber or side view, or a
    wheel centre more than :data:`FAR_OFFSET_mm` from design: the model buckled under the load),
    every negative eigenvalue (a divergent direction: the equilibrium is unstable, its
    "frequency" is printed negative) and a non-symmetric shift above
    :data:`NONSYMMETRIC_SHIFT_LIMIT`. The bundled models at the default static load: tilt 1.3 deg
    at most, no negative eigenvalue, shift 0.002 at most."""
    r = mr.result
    m = r.model
    tilt, offset, where_t, where_o = 0.0, 0.0, "", ""
    for w in m.wheels:
        st = r.wheel_states[w.name]
        ang = np.degrees(np.abs(np.asarray(st.angles_rad, float)))
        t = float(max(ang[0], ang[1]))
        o = float(np.linalg.norm(np.asarray(st.centre_mm, float) - m.hardpoints[w.centre]))
        if t > tilt:
            tilt, where_t = t, w.name
        if o > offset:
            offset, where_o = o, w.name
    freq = np.asarray(mr.frequencies_Hz, float)
    neg = int(np.sum(freq < 0))
    shift = float(mr.nonsymmetric_shift)
    warnings = []
    wheel = (lambda n: f" ({n})") if m.is_axle else (lambda n: "")
    if tilt > FAR_TILT_deg or offset > FAR_OFFSET_mm:
        warnings.append(f"the equilibrium is far from design: the wheel carrier tilted {tilt:.1f} deg{wheel(where_t)}, "
                        f"the wheel centre moved {offset:.0f} mm{wheel(where_o)} (the model may have buckled under the "
                        "load: check the spring preload and --wheel-load-N); these modes are not the design state's")
    if neg:
        warnings.append(f"{neg} negative eigenvalue{'s' if neg > 1 else ''} (lowest {freq.min():.4g} Hz, printed "
                        "negative): the equilibrium is unstable in that direction")
    if shift > NONSYMMETRIC_SHIFT_LIMIT:
        warnings.append(f"the non-symmetric stiffness shifts an eigenvalue by {shift:.1%} (the modes use its "
                        "symmetric part): large loads or rotations at this state")
    return {"n_warnings": len(warnings), "warnings": warnings, "max_tilt_deg": tilt,
            "max_wheel_centre_offset_mm": offset, "negative_eigenvalues": neg, "nonsymmetric_shift": shift}


def _write_csv(path: Path, track) -> Path:
    inputs = sorted({k for t in track for k in t["inputs"]})
    n = max((len(t.get("frequencies_Hz", [])) for t in track), default=0)
    carrier = list(CARRIER_MEANING.values())
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["step", "label", "phase", *inputs, "converged", *[f"f{i + 1}_Hz" for i in range(n)],
                    *[f"{c} mode_Hz" for c in carrier]])
        for t in track:
            fr = t.get("frequencies_Hz", [])
            cm = t.get("carrier_modes_Hz", {})
            w.writerow([t["index"], t["label"], t["phase"], *[repr(float(t["inputs"].get(k, math.nan))) for k in inputs],
                        "true" if t["converged"] else "false", *[repr(v) for v in fr] + [""] * (n - len(fr)),
                        *[repr(cm[c]) if c in cm else "" for c in carrier]])
    return path


def print_outcome(o: ModesOutcome, n: int = 8) -> None:
    s = o.summary
    eq = s["equilibrium"]
    print(f"modes of {s['model']['name']} at {eq['label']}"
          + (f" of {s['sequence']['name']}" if s["sequence"] else "") + f": {s['modes']['n_modes']} modes")
    for m in s["modes"]["modes"][:n]:
        print(f"  {m['mode']:2d}  {m['frequency_Hz']:9.3f} Hz  {m['description']}")
    for w in (s.get("checks") or {}).get("warnings", []):
        print(f"  warning: {w}")
    print(f"  -> {o.out_dir}")


