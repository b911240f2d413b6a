"""The per-step compliance columns in displacement control (issue 26, item 5): the suspension's
own compliance, without the wheel pad's stiffness, as the design matrix and a force-controlled
step at the same state give it (virtual_kc/kc/compliance.py: suspension_tangent)."""
from __future__ import annotations

import numpy as np
import pytest

from virtual_kc.analysis.compliance import suspension_action, wheel_compliance_matrix, wheel_compliance_numpy
from virtual_kc.kc.rows import row_of
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_text
from virtual_kc.model.loading import load_model
from virtual_kc import LoadCase, PointLoad, solve
from virtual_kc.solver.loads import wheel_load
from virtual_kc.model.equations import evaluate

from test_study_axle import MY_CORNER


def _design_step(steps):
    return next(s for s in steps if s.converged and all(v == 0.0 for k, v in s.inputs.items()
                                                        if k.endswith("wheel_travel_mm")))


def _same_state_in_force_control(model, step):
    """The force-controlled solve that holds every wheel with the force its pad carried."""
    loads = tuple(wheel_load(w, (0.0, 0.0, step.channels[model.channel_prefix(w) + "pad_force_N"]))
                  for w in model.wheels)
    r = solve(model, LoadCase(loads=loads))
    assert r.converged
    return r


@pytest.mark.parametrize("model_name", ["double_wishbone.yaml", "macpherson.yaml", "own"])
def test_bounce_design_step_compliance_is_the_force_controlled_one(tmp_path, model_name):
    if model_name == "own":
        (tmp_path / "my_wishbone.yaml").write_text(MY_CORNER)
        m = load_model(tmp_path / "my_wishbone.yaml")
    else:
        m = load_model(model_name)
    steps = list(iter_steps(m, load_sequence("bounce")))
    s = _design_step(steps)
    C = s.compliance_6x6
    ref = wheel_compliance_matrix(_same_state_in_force_control(m, s))
    # the number: before, the pad's 1e6 N/mm gave 1.00003e-06 mm/N here
    assert C[2, 2] > 0.01 and ref[2, 2] > 0.01
    assert abs(C[2, 2] - ref[2, 2]) <= 1e-6 * ref[2, 2]
    np.testing.assert_allclose(C, ref, rtol=0, atol=1e-6 * np.abs(ref).max())
    # the CSV column is that value, exactly
    assert float(row_of(s)["C_dZ_mm_per_Fz_N"]) == C[2, 2]
    # physics: the vertical compliance at the wheel centre is about the inverse of the wheel rate
    # the sequence fits from the pad forces (the same suspension, the same state; within 10 %,
    # the wheel rate being a secant over +-20 mm and measured at the contact patch)
    from virtual_kc.kc.rows import summary_from_rows
    g = summary_from_rows([row_of(x) for x in steps], run_meta(m, load_sequence("bounce")))["gradients"]
    rate = g["wheel_rate_N_per_mm"]["value"]
    assert abs(C[2, 2] * rate - 1.0) < 0.1, (C[2, 2], rate)


def test_the_pad_becomes_the_load_it_carries():
    m = load_model("double_wishbone.yaml")
    r = solve(m, LoadCase(wheel_travel_mm=12.0))
    a = suspension_action(r)
    assert len(a.act_entity) == 0 and len(a.load_entity) == len(r.action.load_entity) + 1
    # the same state is in equilibrium under the pad's force as a load (rounding of 1e4 N terms)
    assert np.abs(evaluate(m, r.x[None, :], a)[0]).max() < 1e-4
    # the numpy reference and the compiled path agree
    C = wheel_compliance_matrix(r)
    np.testing.assert_allclose(C, wheel_compliance_numpy(r), rtol=0, atol=1e-9 * np.abs(C).max())
    # and neither is the pad's
    assert C[2, 2] > 0.01


def test_axle_roll_design_step_without_preload_is_the_design_matrix():
    """With the preloads off and both pads at 0 mm the pads carry nothing: each wheel's block of
    a roll step equals the axle's design compliance matrix (summary.json
    model.axle_compliance_design)."""
    m = load_model("double_wishbone_axle.yaml")
    text = load_sequence("roll").file
    seq = sequence_from_text(open(text).read().replace("  wheel_travel_mm: 0           # both pads",
                                                       "  preload_factor: 0\n  wheel_travel_mm: 0  # both pads"), text)
    assert seq.base_value("preload_factor") == 0.0
    s = _design_step(list(iter_steps(m, seq)))
    assert all(abs(s.channels[f"{w.name}.pad_force_N"]) < 1e-6 for w in m.wheels)
    design = run_meta(m, seq)["model"]["axle_compliance_design"]
    D = np.array(design["values"])[:, :12]
    np.testing.assert_allclose(s.compliance_6x6, D, rtol=0, atol=1e-9 * np.abs(D).max())
    assert s.compliance_6x6[2, 2] > 0.01 and s.compliance_6x6[8, 8] > 0.01


def test_force_controlled_compliance_is_unchanged():
    """No pad: the compliance is the solver tangent's, as before (the compiled shared solve)."""
    m = load_model("double_wishbone.yaml")
    r = solve(m, LoadCase(loads=(PointLoad("upright", "CP", (0, -3000, 4709)),)))
    np.testing.assert_array_equal(wheel_compliance_matrix(r), r.wheel_responses[0])
