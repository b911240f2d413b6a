"""Test sequences: schema and errors, expansion, the step runner, the CSV rows.

The physics checks: every bundled sequence runs on every bundled suspension it applies to (or
fails for its stated reason), an up/down sweep of the linear model comes back to the same state,
warm starts give the states a solve from rest gives, the load structure is the same for every
step, N*m become N*mm exactly once, and a failed step ends or continues the run as asked.
"""
from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from virtual_kc import LoadCase, PointLoad, load_model, solve
from virtual_kc.errors import ConfigError
from virtual_kc.kc.rows import COMPLIANCE_COLUMNS, csv_text, dump_summary, read_csv, row_of, summary_from_rows, write_csv
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import LoadPlan, ModelVariants, iter_steps
from virtual_kc.kc.sequence import INPUTS, Sequence
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_text
from virtual_kc.resources import bundled_names

SEQUENCES = bundled_names("test_sequences")
MODELS = bundled_names("config")
_models = {}


def model(name):
    if name not in _models:
        _models[name] = load_model(name)
    return _models[name]


def test_bundled_sequences_exist():
    for name in ("lateral.yaml", "longitudinal_braking.yaml", "longitudinal_traction.yaml", "aligning_torque.yaml",
                 "steer.yaml", "bounce.yaml", "paper_load_cases.yaml", "sensitivity.yaml", "nonlinear_n8_ramp.yaml",
                 "overload.yaml"):
        assert name in SEQUENCES


# ------------------------------------------------------------------------------------------------
# Every bundled sequence on every bundled suspension it applies to
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq_name", SEQUENCES)
def test_bundled_sequence_runs_on_every_suspension_it_applies_to(seq_name):
    full = load_sequence(seq_name)
    assert full.description and full.n_steps >= 1
    seq = full.thinned(3)  # both ends of every sweep: the peak loads stay
    ran = 0
    for mname in MODELS:
        m = model(mname)
        if not seq.applies(m):  # by what the model has (requires:), or tied to named models (applies_to:)
            with pytest.raises(ConfigError, match="applies_to" if not seq.missing(m) else "requires"):
                seq.check_model(m)
            continue
        try:
            steps = list(iter_steps(m, seq))
        except ConfigError as e:  # the one stated reason a generic sequence cannot run: no steering rack
            assert "rack" in str(e) and not any(b.side_a == "rack" for b in m.bushings), str(e)
            continue
        ran += 1
        if seq.expect == "convergence":
            bad = [(s.label, s.message) for s in steps if not s.converged]
            assert not bad and len(steps) == seq.n_steps, f"{seq_name} on {mname}: {bad}"
            assert all(s.ok for s in steps)
        else:
            last = steps[-1]
            assert not last.converged and len(steps) < seq.n_steps, f"{seq_name} on {mname} did not fail"
            assert "did not converge" in last.message and 0.0 <= last.load_fraction < 1.0
            assert all(s.converged for s in steps[:-1])
    assert ran >= 1, f"{seq_name} runs on no bundled model"


def test_overload_fails_where_the_comment_says():
    steps = list(iter_steps(None, load_sequence("overload")))
    fail = steps[-1]
    assert not fail.converged
    reached = -34000 + fail.load_fraction * (fail.inputs["Fy_N"] + 34000)
    assert -36000 < reached < -34000  # between 34 and 36 kN inward
    assert steps[-2].channels["dZ_mm"] < -200  # already an unphysical deflection before it gives up


# ------------------------------------------------------------------------------------------------
# Schema errors: file, line, field path, found, expected
# ------------------------------------------------------------------------------------------------
GOOD = """\
name: t
reports: [lateral_steer]
base: {Fz_N: 4709}
phases:
  - name: sweep
    sweep:
      Fy_N: {from: -1000, to: 1000, steps: 5}
"""


def err(text, file="seq.yaml"):
    with pytest.raises(ConfigError) as e:
        sequence_from_text(text, file)
    return e.value


@pytest.mark.parametrize("steps, found", [("0", "step count 0"), ("-3", "step count -3"), ("2.5", "2.5"),
                                          ("ten", "'ten'")])
def test_bad_step_counts(steps, found):
    e = err(GOOD.replace("steps: 5", f"steps: {steps}"))
    assert (e.file, e.line, e.field) == ("seq.yaml", 7, "phases[0].sweep.Fy_N.steps")
    assert found in e.found and ">= 1" in e.expected


def test_unknown_input_with_did_you_mean():
    e = err(GOOD.replace("Fy_N: {from", "Fy: {from"))
    assert (e.line, e.field) == (7, "phases[0].sweep.Fy")
    assert "unknown input 'Fy'" in e.found and "did you mean 'Fy_N'" in e.expected
    e = err(GOOD.replace("base: {Fz_N: 4709}", "base: {Mz_Nmm: 5}"))
    assert e.field == "base.Mz_Nmm" and "N*m" in e.expected and "Mz_Nm" in e.expected


def test_unknown_gradient_with_did_you_mean():
    e = err(GOOD.replace("[lateral_steer]", "[lateral_stear]"))
    assert (e.line, e.field) == (2, "reports[0]") and "did you mean 'lateral_steer'" in e.expected


def test_gradient_needs_a_sweep_of_its_input():
    e = err(GOOD.replace("[lateral_steer]", "[bump_steer]"))
    assert e.field == "reports[0]" and "wheel_travel_mm" in e.expected


def test_missing_model_names_the_field():
    e = err("name: t\nmodel: no_such_model.yaml\nphases: [{name: a, steps: [{Fz_N: 1}]}]\n")
    assert (e.line, e.field) == (2, "model") and "no_such_model.yaml" in e.found
    assert "double_wishbone.yaml" in e.expected


@pytest.mark.parametrize("text, line, field, expect", [
    ("name: t\nphase: []\n", 2, "phase", "did you mean 'phases'"),
    ("name: t\nphases: []\n", 2, "phases", "non-empty"),
    ("name: t\nphases: [{name: a}]\n", 2, "phases[0]", "exactly one of sweep"),
    ("name: t\nphases: [{name: a, steps: [{Fz_N: 1}], sweep: {Fz_N: {from: 0, to: 1, steps: 2}}}]\n", 2,
     "phases[0]", "exactly one of sweep"),
    ("name: t\nphases:\n - name: a\n   sweep:\n     Fx_N: {from: 0, to: 1, steps: 2}\n     Fy_N: {from: 0, to: 1, steps: 3}\n",
     4, "phases[0].sweep", "same steps"),
    ("name: t\nphases: [{name: a, sweep: {Fz_N: {from: 0, to: 1, steps: 1}}}]\n", 2, "phases[0].sweep.Fz_N.steps",
     "at least 2 points"),
    ("name: t\nphases: [{name: a, hold: -1, steps: [{Fz_N: 1}]}]\n", 2, "phases[0].hold", ">= 0"),
    ("name: t\nphases: [{name: a, repeat: 0, steps: [{Fz_N: 1}]}]\n", 2, "phases[0].repeat", ">= 1"),
    ("name: t\nphases: [{name: a, load_at: wheel, steps: [{Fz_N: 1}]}]\n", 2, "phases[0].load_at", "contact_patch"),
    ("name: t\nphases: [{name: a, load_at: [0, 1], steps: [{Fz_N: 1}]}]\n", 2, "phases[0].load_at", "[x, y, z]"),
    ("name: t\nphases: [{name: a, set: {Fy_N: 1}, sweep: {Fy_N: {from: 0, to: 1, steps: 2}}}]\n", 2,
     "phases[0].sweep", "each input in one of"),
    ("name: t\nphases: [{name: a, steps: [{Fz_N: 1e9}]}]\n", 2, "phases[0].steps[0].Fz_N", "|value| <="),
    ("name: t\nphases: [{name: a, steps: [{Fz_N: 1}]}, {name: a, steps: [{Fz_N: 2}]}]\n", 2, "phases[1].name",
     "unique"),
    ("name: t\nparameters: {K: {bushing_scales: {group: chassis}}}\nphases: [{name: a, steps: [{K: 1}]}]\n", 2,
     "parameters.K.bushing_scales", "did you mean 'bushing_scale'"),
    ("name: t\nparameters: {K: {bushing_scale: {group: chassis}}}\nphases: [{name: a, steps: [{K: -1}]}]\n", 3,
     "phases[0].steps[0].K", "positive"),
    ("name: t\nparameters: {Fx_N: {bushing_scale: {group: chassis}}}\nphases: [{name: a, steps: [{Fz_N: 1}]}]\n", 2,
     "parameters.Fx_N", "not an input"),
    ("name: t\nphases: [{name: a, for_each: {Fz_N: [1, 2, 1]}, steps: [{}]}]\n", 2, "phases[0].for_each.Fz_N",
     "distinct values"),
    ("name: t\nexpect: failure\nphases: [{name: a, steps: [{Fz_N: 1}]}]\n", 2, "expect", "non_convergence"),
    ("name: t\nreports: [{name: lateral_steer, by: K}]\nphases: [{name: a, sweep: {Fy_N: {from: 0, to: 1, steps: 2}}}]\n",
     2, "reports[0].by", "an input or parameter"),
    ("name: t\nreports: [{name: lateral_steer, window: 0}]\nphases: [{name: a, sweep: {Fy_N: {from: 0, to: 1, steps: 2}}}]\n",
     2, "reports[0].window", "positive"),
    ("name: t\nphases: [{name: a, steps: [{Fz_N: 1}]\n", 3, "<yaml>", "valid YAML"),
])
def test_schema_errors(text, line, field, expect):
    e = err(text)
    assert e.file == "seq.yaml" and e.line == line and e.field == field, (e.line, e.field, str(e))
    assert expect in e.expected or expect in e.found, str(e)
    assert str(e).startswith(f"seq.yaml:{line}: {field}: found ")


def test_total_step_limit():
    e = err("name: t\nphases: [{name: a, repeat: 10000, sweep: {Fz_N: {from: 0, to: 1, steps: 10000}}}]\n")
    assert e.field == "phases" and "at most" in e.expected


def test_missing_sequence_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_sequence(tmp_path / "nope.yaml")
    assert "no such test sequence" in e.value.found and "lateral.yaml" in e.value.expected


def test_sequence_does_not_apply_to_model():
    with pytest.raises(ConfigError, match="applies_to"):
        load_sequence("paper_load_cases").check_model(model("macpherson.yaml"))


def test_parameter_group_and_rod_checked_against_the_model():
    seq = sequence_from_text("name: t\nparameters: {S: {rod_rate_scale: {rod: coil}}}\n"
                             "phases: [{name: a, steps: [{S: 2}]}]\n")
    with pytest.raises(ConfigError, match="spring rod 'coil'"):
        seq.check_model(model("double_wishbone.yaml"))
    seq = sequence_from_text("name: t\nparameters: {K: {bushing_scale: {group: frame}}}\n"
                             "phases: [{name: a, steps: [{K: 2}]}]\n")
    with pytest.raises(ConfigError, match="bushing group 'frame'"):
        seq.check_model(model("double_wishbone.yaml"))


_scalar = st.one_of(st.none(), st.booleans(), st.integers(-5, 20), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from(["", "x", "Fy_N", "contact_patch", "lateral_steer", "centre", "K"]))
_key = st.sampled_from(["name", "phases", "sweep", "steps", "Fy_N", "Fz_N", "Mz_Nm", "from", "to", "hold", "repeat",
                        "up_down", "from_rest", "load_at", "base", "reports", "set", "for_each", "parameters",
                        "label", "window", "by", "input", "model", "applies_to", "expect", "bushing_scale",
                        "group", "part", "rod", "wheel_travel_mm", "rack_mm", "preload_factor", "junk"])
_tree = st.recursive(_scalar, lambda ch: st.one_of(st.lists(ch, max_size=4), st.dictionaries(_key, ch, max_size=5)),
                     max_leaves=25)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(_key, _tree, max_size=6))
def test_loader_fuzz_only_config_errors(data):
    """Whatever the YAML holds, the loader returns a Sequence or raises a ConfigError."""
    data.setdefault("name", "fuzz")
    data.setdefault("model", "double_wishbone.yaml")
    text = yaml.safe_dump(data)
    try:
        seq = sequence_from_text(text, "fuzz.yaml")
    except ConfigError as e:
        assert e.file == "fuzz.yaml" and str(e).startswith("fuzz.yaml")
        return
    assert isinstance(seq, Sequence)
    seq.steps()


# ------------------------------------------------------------------------------------------------
# Expansion
# ------------------------------------------------------------------------------------------------
def test_expansion_up_down_hold_repeat_for_each():
    seq = sequence_from_text("""
name: t
parameters: {K: {bushing_scale: {group: chassis}}}
base: {Fz_N: 100}
phases:
  - name: a
    for_each: {K: {from: 0.4, to: 0.8, steps: 3}}
    repeat: 2
    hold: 1
    up_down: true
    set: {rack_mm: 2}
    sweep: {Fy_N: {from: 0, to: 300, steps: 4}}
  - name: cases
    from_rest: true
    steps:
      - {label: one, Fx_N: 5}
      - {Fy_N: 7, load_at: centre}
""")
    steps = seq.steps()
    assert len(steps) == seq.n_steps == 3 * 2 * (4 + 3 + 1) + 2
    assert [s.index for s in steps] == list(range(len(steps)))
    assert len({s.label for s in steps}) == len(steps)
    first = steps[:8]
    assert [s.inputs["Fy_N"] for s in first] == [0, 100, 200, 300, 200, 100, 0, 0]
    assert [s.direction for s in first] == ["up"] * 4 + ["down"] * 3 + ["hold"]
    assert first[0].label == "a/K=0.4/rep1/up/000" and first[7].label == "a/K=0.4/rep1/hold/000"
    assert {s.inputs["K"] for s in steps[:-2]} == {0.4, 0.6, 0.8}  # 0.6 exactly, not 0.6000000000000001
    assert all(s.inputs["rack_mm"] == 2 and s.inputs["Fz_N"] == 100 for s in steps[:-2])
    one, two = steps[-2:]
    assert one.label == "one" and one.from_rest and one.inputs["Fx_N"] == 5 and one.inputs["Fy_N"] == 0
    assert one.inputs["rack_mm"] == 0 and one.inputs["K"] == 1.0  # set/for_each belong to their phase only
    assert two.label == "cases/step/001" and two.load_at == "centre"
    assert seq.inputs == ("Fx_N", "Fy_N", "Fz_N", "rack_mm", "K")
    assert seq.load_points == ("contact_patch", "centre")


def test_thinned_keeps_the_ends():
    seq = load_sequence("sensitivity").thinned(3)
    vals = sorted({(s.phase, s.inputs["K"]) for s in seq.steps()})
    assert [k for p, k in vals if p == "ground"] == [0.4, 1.2, 2.0]
    fx = sorted({s.inputs["Fx_N"] for s in seq.steps() if s.phase == "ground"})
    assert fx == [-7000.0, 0.0, 7000.0]


# ------------------------------------------------------------------------------------------------
# Loads: constant structure, units
# ------------------------------------------------------------------------------------------------
def test_load_structure_is_constant_and_moments_are_converted_once():
    seq = load_sequence("paper_load_cases")
    m = model("double_wishbone.yaml")
    plan = LoadPlan(m, seq)
    cases = [plan.load_case(s.inputs, s.load_at) for s in seq.steps()]
    structure = {tuple((pl.body, str(pl.point)) for pl in lc.loads) for lc in cases}
    assert len(structure) == 1 and len(cases[0].loads) == 2  # contact patch and the curb point [0, 750, 200]
    n5, n7, n10 = cases[4], cases[6], cases[9]
    assert n5.loads[0].force_N == (3139.2, 0.0, 4138.0)
    assert n5.loads[0].moment_Nmm == (0.0, 1004544.0, 0.0)  # 1004.544 N*m
    assert n7.loads[0].moment_Nmm == (0.0, 1004544.0, 92600.0) and n7.rack_mm == -20.0
    assert n10.loads[0].force_N == (0.0, 0.0, 0.0) and n10.loads[1].force_N == (0.0, -7500.0, 4709.0)
    assert n10.loads[1].point == (0.0, 750.0, 200.0)
    assert all(lc.wheel_travel_mm is None and lc.preload_factor == 1.0 for lc in cases)


def test_wheel_centre_inputs_and_wheel_pad():
    seq = sequence_from_text("name: t\nphases: [{name: a, steps: [{Fx_wc_N: 10, Fz_N: 5, wheel_travel_mm: 3}, {}]}]\n")
    m = model("double_wishbone.yaml")
    plan = LoadPlan(m, seq)
    a, b = [plan.load_case(s.inputs, s.load_at) for s in seq.steps()]
    assert [pl.point for pl in a.loads] == ["CP", "WC"]
    assert a.loads[0].force_N == (0.0, 0.0, 5.0) and a.loads[1].force_N == (10.0, 0.0, 0.0)
    assert a.wheel_travel_mm == 3.0 and b.wheel_travel_mm == 0.0  # the pad is there all run


# ------------------------------------------------------------------------------------------------
# Runner physics
# ------------------------------------------------------------------------------------------------
def test_up_down_sweep_of_the_linear_model_returns_to_the_same_state():
    seq = sequence_from_text("""
name: t
base: {Fz_N: 4709}
phases: [{name: a, up_down: true, sweep: {Fy_N: {from: 0, to: 4000, steps: 9}}}]
""")
    steps = list(iter_steps(model("double_wishbone.yaml"), seq))
    assert len(steps) == 17 and all(s.converged for s in steps)
    up = {s.inputs["Fy_N"]: s for s in steps if s.extra["direction"] == "up"}
    for s in steps:
        if s.extra["direction"] == "down":
            u = up[s.inputs["Fy_N"]]
            for k, v in s.channels.items():
                assert v == pytest.approx(u.channels[k], abs=1e-6), k
    first, last = steps[0], steps[-1]
    assert np.allclose(first.wheel_centre_mm, last.wheel_centre_mm, atol=1e-7)
    for name, b in first.bushings.items():
        assert np.allclose(b.force_local_N, last.bushings[name].force_local_N, atol=1e-4)
    assert abs(steps[8].channels["dToe_deg"] - first.channels["dToe_deg"]) > 0.5  # it did go somewhere


def test_warm_start_gives_the_states_of_solves_from_rest():
    seq = load_sequence("nonlinear_n8_ramp")
    warm = list(iter_steps(None, seq))
    m = model("double_wishbone_nonlinear.yaml")
    for s in (warm[4], warm[-1]):
        i = s.inputs
        lc = LoadCase(loads=(PointLoad("upright", "CP", (i["Fx_N"], i["Fy_N"], i["Fz_N"]), (0, 0, i["Mz_Nm"] * 1000)),),
                      rack_mm=i["rack_mm"], preload_factor=i["preload_factor"])
        r = solve(m, lc)
        for k in ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg"):
            assert s.channels[k] == pytest.approx(r.channels[k], abs=1e-6)
    assert warm[-1].inputs["preload_factor"] == 1.0 and warm[0].inputs["preload_factor"] == pytest.approx(0.1)
    assert warm[-1].inputs["Fz_N"] == 8009.0 and warm[-1].inputs["rack_mm"] == -20.0


OVER = """
name: t
base: {Fz_N: 4709}
phases:
  - {name: big, sweep: {Fy_N: {from: -1000, to: -60000, steps: 2}}}
  - {name: after, steps: [{Fy_N: -2000}]}
"""


def test_failed_step_stops_the_run():
    steps = list(iter_steps(model("double_wishbone.yaml"), sequence_from_text(OVER)))
    assert [s.converged for s in steps] == [True, False]
    assert steps[1].dominant_equations and steps[1].load_fraction < 1


def test_failed_step_then_continue_restarts_from_the_last_converged_state():
    steps = list(iter_steps(model("double_wishbone.yaml"), sequence_from_text(OVER), on_failure="continue"))
    assert [s.converged for s in steps] == [True, False, True]
    r = solve(model("double_wishbone.yaml"),
              LoadCase(loads=(PointLoad("upright", "CP", (0, -2000, 4709), (0, 0, 0)),)))
    assert steps[2].channels["dY_mm"] == pytest.approx(r.channels["dY_mm"], abs=1e-6)


def test_bad_on_failure_value():
    with pytest.raises(ValueError):
        iter_steps(None, load_sequence("lateral"), on_failure="retry")


def test_parameters_build_one_model_per_value_and_scale_what_they_say():
    seq = sequence_from_text("""
name: t
parameters:
  K: {bushing_scale: {group: chassis, part: all}}
  S: {rod_rate_scale: {rod: spring}}
base: {wheel_travel_mm: 10}
phases:
  - {name: a, repeat: 2, for_each: {K: [1, 2]}, steps: [{}]}
  - {name: b, steps: [{wheel_travel_mm: -10}, {S: 2, wheel_travel_mm: -10}, {S: 2}]}
""")
    m = model("double_wishbone.yaml")
    variants = ModelVariants(m, seq)
    for s in seq.steps():
        variants.get(s.inputs)
    assert len(variants) == 3  # K=1/S=1 is the model itself; K=2; S=2
    steps = list(iter_steps(m, seq))
    pad = [s.channels["pad_force_N"] for s in steps]
    assert pad[0] == pytest.approx(pad[1], rel=1e-9) and pad[2] == pytest.approx(pad[3], rel=1e-9)
    assert pad[2] > pad[0]  # stiffer chassis bushings
    assert len({s.label for s in steps}) == len(steps)
    # the warm start from the S=1 state is not in equilibrium for the S=2 model: the solver's
    # homotopy ramps that residual away, so no fallback solve from rest is needed
    assert "warm_start_failed" not in steps[5].extra and steps[5].converged
    rate1 = (pad[0] - pad[4]) / (steps[0].channels["dZ_mm"] - steps[4].channels["dZ_mm"])
    rate2 = (pad[6] - pad[5]) / (steps[6].channels["dZ_mm"] - steps[5].channels["dZ_mm"])
    assert rate2 > 1.4 * rate1  # twice the spring rate: a much stiffer wheel rate
    s2 = variants.get({"K": 1.0, "S": 2.0})
    assert s2.spring_rod("spring").axial(1.0) == pytest.approx(120.0)
    assert m.spring_rod("spring").axial(1.0) == pytest.approx(60.0)
    assert s2.spring_rod("spring").preload_N == m.spring_rod("spring").preload_N


def test_steps_carry_inputs_direction_and_the_compliance_matrix():
    steps = list(iter_steps(None, load_sequence("longitudinal_traction")))
    s = steps[0]
    assert s.label == "static" and s.extra["direction"] == "step" and s.inputs == {"Fz_N": 4709.0, "Fx_wc_N": 0.0}
    C = s.compliance_6x6
    assert C is not None and C.shape == (6, 6) and np.all(np.isfinite(C))
    # the tangent compliance dX/dFx at the wheel centre against the fitted traction compliance
    g = summary_from_rows([row_of(x) for x in steps], run_meta(model("double_wishbone.yaml"),
                                                            load_sequence("longitudinal_traction")))["gradients"]
    assert C[0, 0] * 1000 == pytest.approx(g["longitudinal_compliance_mm_per_kN@Fx_wc_N"]["value"], rel=0.01)


# ------------------------------------------------------------------------------------------------
# Rows, CSV, summary
# ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lateral_steps():
    return list(iter_steps(None, load_sequence("lateral")))


def test_row_has_the_required_columns_and_exact_values(lateral_steps):
    s = lateral_steps[5]
    row = row_of(s)
    required = ["step", "label", "phase", "dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg",
                "dTrack_mm", "dWheelbase_mm", "Fy_N", "Fz_N", "spring.force_N", "spring.deformation_mm",
                "trackrod.force_N", "rack_force_N", "converged", "iterations", "substeps", "residual_N",
                "residual_Nmm", "solve_ms", "equilibrium_error", "C_dY_mm_per_Fy_N", "C_rz_deg_per_Mz_Nmm"]
    for k in required:
        assert k in row, k
    assert list(row)[:3] == ["step", "label", "phase"]
    for k, v in s.channels.items():
        assert float(row[k]) == v  # exact, not rounded
    assert float(row["Fy_N"]) == s.inputs["Fy_N"] and row["step"] == "5" and row["converged"] == "true"
    for b in ("UAFc", "LARc", "TRw"):
        for c in ("Fx_N", "Fy_N", "Fz_N", "Mx_Nmm", "My_Nmm", "Mz_Nmm"):
            assert f"{b}.{c}" in row
    assert float(row["LARc.Fy_N"]) == s.bushings["LARc"].force_local_N[1]
    assert float(row["C_dY_mm_per_Fy_N"]) == s.compliance_6x6[1, 1]
    assert sum(k.startswith("C_") for k in row) == 36 and set(COMPLIANCE_COLUMNS) <= set(row)


def test_csv_round_trip_and_summary_is_a_pure_function(tmp_path, lateral_steps):
    rows = [row_of(s) for s in lateral_steps]
    p = write_csv(tmp_path / "results.csv", rows)
    assert read_csv(p) == rows
    assert p.read_text() == csv_text(rows)
    assert not (tmp_path / "results.csv.partial").exists()
    m = model("double_wishbone.yaml")
    meta = run_meta(m, load_sequence("lateral"), run_dir="x", started="2024-01-01T00:00:00+00:00")
    meta2 = json.loads(json.dumps(meta))  # what a recorder stores and reads back
    a = dump_summary(summary_from_rows(rows, meta))
    b = dump_summary(summary_from_rows(read_csv(p), meta2))
    assert a == b
    d = json.loads(a)
    assert list(d) == sorted(d) and a.endswith("}\n") and '\n  "format"' in a
    assert d["steps"]["all_converged"] and d["status"] == "complete" and d["steps"]["planned"] == 34
    per = d["solver"]["per_step"][3]
    assert set(per) == {"step", "label", "converged", "iterations", "substeps", "residual_N", "residual_Nmm",
                        "solve_ms"}


def test_summary_status_of_partial_and_failed_runs(lateral_steps):
    rows = [row_of(s) for s in lateral_steps]
    meta = run_meta(model("double_wishbone.yaml"), load_sequence("lateral"))
    assert summary_from_rows(rows[:10], meta)["status"] == "interrupted"
    bad = dict(rows[9], converged="false", message="load step too small")
    s = summary_from_rows(rows[:9] + [bad], meta)
    assert s["status"] == "stopped at a failed step" and s["steps"]["failures"][0]["label"] == bad["label"]
    assert not s["steps"]["all_converged"]


def test_the_readme_example_is_a_valid_sequence():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    part = text.split("### Schema, with one annotated example", 1)[1]
    example = part.split("```yaml\n", 1)[1].split("```", 1)[0]
    seq = sequence_from_text(example, "README.md")
    assert seq.name == "my_lateral" and [r.key for r in seq.reports] == ["lateral_steer_deg_per_kN",
                                                                         "lateral_camber_deg_per_kN"]
    steps = list(iter_steps(None, seq.thinned(2)))
    assert steps and all(s.converged for s in steps)


def test_a_dot_slash_model_path_is_relative_to_the_sequence_file(tmp_path, monkeypatch):
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "car.yaml").write_text((Path(__file__).resolve().parents[1] / "config" / "macpherson.yaml").read_text())
    (sub / "s.yaml").write_text("name: rel\nmodel: ./car.yaml\nbase: {Fz_N: 4709}\n"
                                "phases:\n  - name: a\n    steps: [{}]\n")
    monkeypatch.chdir(tmp_path)  # the working directory has no car.yaml
    seq = load_sequence(str(sub / "s.yaml"))
    assert seq.model_path == str((sub / "car.yaml").absolute())
