"""Every gradient in summary.json carries what it takes to refit it (issue 14, section 4).

For each gradient the summary lists the channel, its sign factor, the regressor (the driving
input or a channel), its sign factor, the scale and the fit window with the inputs held fixed. A
refit here, with numpy's least squares and nothing but those fields and the CSV rows, must give the
reported value to 1e-10, on a left and on a right wheel (where every "outward" gradient has the
regressor sign -1, and brake steer, aligning-torque steer and wheel recession have sign factors
that are not +1).
"""
from __future__ import annotations

import numpy as np
import pytest

from virtual_kc import load_model
from virtual_kc.kc.rows import row_of, summary_from_rows
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import load_sequence

SEQUENCES = ("lateral", "longitudinal_braking", "longitudinal_traction", "aligning_torque", "steer", "bounce")


def _refit(g, rows) -> float:
    w = g["window"]
    sel = []
    for r in rows:
        if r["converged"] != "true" or not w["from"] - 1e-9 <= float(r[g["input"]]) <= w["to"] + 1e-9:
            continue
        if any(n in r and abs(float(r[n]) - v) > 1e-9 * max(1.0, abs(v)) for n, v in g["fixed"].items()):
            continue
        sel.append(r)
    x = np.array([g["regressor_sign"] * float(r[g["regressor"]]) for r in sel])
    y = np.array([g["channel_sign"] * float(r[g["channel"]]) for r in sel])
    A = np.column_stack([x, np.ones_like(x)])
    slope = np.linalg.lstsq(A, y, rcond=None)[0][0]
    assert len(sel) == g["n_points"]
    return float(slope * g["scale"])


@pytest.fixture(scope="module", params=["macpherson", "macpherson_right"])
def runs(request):
    m = load_model(request.param)
    out = []
    for name in SEQUENCES:
        seq = load_sequence(name)
        rows = [row_of(s) for s in iter_steps(m, seq)]
        out.append((m, rows, summary_from_rows(rows, run_meta(m, seq))["gradients"]))
    return out


def test_every_gradient_refits_from_its_listed_fields(runs):
    n = 0
    for model, rows, grads in runs:
        for key, g in grads.items():
            assert g["status"] == "ok", (key, g)
            v = _refit(g, rows)
            assert abs(v - g["value"]) <= 1e-10 * max(1.0, abs(g["value"])), (model.name, key, v, g["value"])
            n += 1
    assert n >= 20


def test_sign_factors_are_the_ones_the_definitions_need(runs):
    model, _, _ = runs[0]
    grads = {k: g for _, _, gs in runs for k, g in gs.items()}
    s = float(model.side_sign)
    assert grads["brake_steer_deg_per_kN"]["regressor_sign"] == -1.0  # per kN of braking force, -Fx
    assert grads["aligning_torque_steer_deg_per_100Nm"]["channel_sign"] == -1.0
    assert grads["aligning_torque_steer_deg_per_100Nm"]["regressor_sign"] == s
    assert grads["wheel_recession_mm_per_m"]["channel_sign"] == -1.0  # rearward
    for k in ("lateral_steer_deg_per_kN", "lateral_compliance_mm_per_kN", "lateral_compliance_cp_mm_per_kN",
              "scrub_change_mm_per_kN", "toe_per_rack_deg_per_mm"):
        assert grads[k]["regressor_sign"] == s, k  # outward / towards the wheel's side
    assert grads["steering_gain_deg_per_mm"]["regressor_sign"] == 1.0  # rack travel along +Y on both sides
    # the contact patch is not the wheel centre: with the camber gain the two track changes differ
    # (this MacPherson's high roll centre moves the patch outward 165 mm/m, the centre 13 mm/m)
    assert abs(grads["track_change_cp_mm_per_m"]["value"] - grads["track_change_mm_per_m"]["value"]) > 50.0


def test_left_and_right_wheel_report_the_same_gradients():
    """Mirror symmetry of the conventions, including the new geometry gradients."""
    vals = []
    for name in ("macpherson", "macpherson_right"):
        m = load_model(name)
        g = {}
        for seq_name in ("lateral", "bounce", "steer"):
            seq = load_sequence(seq_name)
            rows = [row_of(s) for s in iter_steps(m, seq)]
            g.update(summary_from_rows(rows, run_meta(m, seq))["gradients"])
        vals.append(g)
    left, right = vals
    for k in left:
        if k == "steering_gain_deg_per_mm":  # ISO steer angle, positive left: the rack steers both wheels alike,
            continue                         # so a mirrored rack travel (-Y on the right) is not what the sweep does
        assert left[k]["value"] == pytest.approx(right[k]["value"], rel=1e-6, abs=1e-9), k
