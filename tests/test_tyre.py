"""Issue 30, item 2: the tyre's vertical rate (``wheel.tyre``) and the ride rate, on a corner
written here (tests/test_spin_axis.py's own SLA corner, not a bundled file)."""
from __future__ import annotations

import json

import pytest

from test_spin_axis import corner_text
from virtual_kc import LoadCase, solve
from virtual_kc.analysis.breakdown import design_breakdown
from virtual_kc.apps.run import run_sequence
from virtual_kc.errors import ConfigError
from virtual_kc.model.loading import model_from_text
from virtual_kc.solver.loads import PAD_RATE_N_per_mm, to_action

KT = 250.0


def _corner(extra=""):
    return model_from_text(corner_text(extra), "my_sla_corner.yaml")


def test_tyre_rate_is_the_pad_rate():
    plain, tyred = _corner(), _corner(f", tyre: {{vertical_rate_N_per_mm: {KT}}}")
    assert plain.wheel.tyre_vertical_rate_N_per_mm is None and tyred.wheel.tyre_vertical_rate_N_per_mm == KT
    lc = LoadCase(wheel_travel_mm=10.0)
    assert to_action(plain, lc).act_rate_N_per_mm.tolist() == [PAD_RATE_N_per_mm]
    assert to_action(tyred, lc).act_rate_N_per_mm.tolist() == [KT]
    r = solve(tyred, lc)
    f = float(r.details["act_force_N"][0][0])
    z = float(r.wheel_states["wheel"].contact_patch_mm[2] - tyred.hardpoints["patch"][2])
    assert f == pytest.approx(KT * (10.0 - z), rel=1e-9)  # the tyre deflects by its force over its rate
    assert f > 1000.0 and 10.0 - z > 1.0  # the pad (ground) travel 0 is the unloaded tyre at the design patch height


def test_ride_rate_is_wheel_rate_in_series_with_the_tyre(tmp_path):
    plain, tyred = _corner(), _corner(f", tyre: {{vertical_rate_N_per_mm: {KT}}}")
    g = {}
    for name, m in (("plain", plain), ("tyred", tyred)):
        out = run_sequence("bounce", model=m, out_dir=tmp_path / name, mcap=False, rerun=None, progress=False,
                           plots=False)
        assert out.exit_code == 0
        g[name] = json.loads((tmp_path / name / "summary.json").read_text())["gradients"]
    k_cp = design_breakdown(plain, "bounce")["total"]  # the tangent wheel rate per mm of patch travel
    # without a tyre the ride rate is the wheel rate at the patch (the rig pad's 1e6 N/mm in series)
    assert g["plain"]["ride_rate_N_per_mm"]["value"] == pytest.approx(k_cp, rel=0.02)
    series = 1.0 / (1.0 / k_cp + 1.0 / KT)
    assert g["tyred"]["ride_rate_N_per_mm"]["value"] == pytest.approx(series, rel=0.02)
    assert g["tyred"]["ride_rate_N_per_mm"]["value"] < 0.9 * g["plain"]["ride_rate_N_per_mm"]["value"]
    # the wheel rate (per mm of wheel-centre travel) is the suspension's: the same with the tyre
    assert g["tyred"]["wheel_rate_N_per_mm"]["value"] == pytest.approx(g["plain"]["wheel_rate_N_per_mm"]["value"],
                                                                       rel=0.02)


@pytest.mark.parametrize("tyre, words", [
    ("tyre: {vertical_rate_N_per_mm: -5}", ("vertical_rate_N_per_mm", "positive")),
    ("tyre: {rate: 250}", ("rate",)),
    ("tyre: 250", ("tyre",)),
])
def test_bad_tyre_input_names_file_and_field(tyre, words):
    with pytest.raises(ConfigError) as e:
        _corner(", " + tyre)
    text = str(e.value)
    assert "my_sla_corner.yaml" in text
    for w in words:
        assert w in text
