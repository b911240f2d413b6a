"""An infinite swing arm or instant centre (issue 26, item 4) is written as such in the files for
people: an empty cell in results.csv, null in summary.json (named in design_geometry.infinite),
"∞" in the report; the step stream keeps the finite stand-in +-MAX_LENGTH_mm (1 km), so every
sink still publishes the step."""
from __future__ import annotations

import dataclasses
import json

import pytest

from virtual_kc.analysis import metrics
from virtual_kc.kc.rows import INFINITE_mm, is_infinite, row_of
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.model.loading import load_model


def test_the_stand_in_is_the_metrics_clip():
    assert INFINITE_mm == metrics.MAX_LENGTH_mm
    assert metrics._ratio(1.0, 0.0) == metrics.MAX_LENGTH_mm and metrics._ratio(-1.0, 1e-30) == -metrics.MAX_LENGTH_mm


def test_a_step_with_an_instant_centre_at_infinity_has_empty_cells():
    step = list(iter_steps("macpherson_axle.yaml", load_sequence("bounce_parallel")))[0]
    ch = dict(step.channels)
    assert all(abs(v) < INFINITE_mm for v in ch.values())
    ch["front_left.fv_swing_arm_mm"] = metrics.MAX_LENGTH_mm
    ch["front_right.sv_ic_height_mm"] = -metrics.MAX_LENGTH_mm
    ch["axle_roll_centre_height_mm"] = metrics.MAX_LENGTH_mm
    inf = dataclasses.replace(step, channels=ch)
    assert inf.ok  # still a valid, published step
    row, ref = row_of(inf), row_of(step)
    for k in ("front_left.fv_swing_arm_mm", "front_right.sv_ic_height_mm", "axle_roll_centre_height_mm"):
        assert row[k] == "" and ref[k] != ""
    assert {k: v for k, v in row.items() if k not in ("front_left.fv_swing_arm_mm", "front_right.sv_ic_height_mm",
                                                      "axle_roll_centre_height_mm")} == \
        {k: v for k, v in ref.items() if k not in ("front_left.fv_swing_arm_mm", "front_right.sv_ic_height_mm",
                                                   "axle_roll_centre_height_mm")}
    # a large finite length, and a channel that is not a length, are numbers
    assert not is_infinite("front_left.fv_swing_arm_mm", 0.99e6) and not is_infinite("spring_L.force_N", 2e6)


def test_design_geometry_at_infinity_is_null_in_json_and_infinity_in_the_report(monkeypatch, tmp_path):
    real = metrics.design_metrics

    def parallel_in_side_view(model, **kw):  # as a linkage with exactly parallel pivot axes gives it
        d = real(model, **kw)
        d["sv_swing_arm_mm"] = -metrics.MAX_LENGTH_mm
        return d

    monkeypatch.setattr(metrics, "design_metrics", parallel_in_side_view)
    m = load_model("double_wishbone.yaml")
    seq = load_sequence("lateral")
    g = run_meta(m, seq)["model"]["design_geometry"]
    assert g["values"]["sv_swing_arm_mm"] is None and g["infinite"] == {"sv_swing_arm_mm": "-"}
    assert g["values"]["fv_swing_arm_mm"] == pytest.approx(-8643.1, abs=0.1)
    assert json.loads(json.dumps(g, allow_nan=False)) == g
    from virtual_kc.report.run_report import _design_geometry_table
    html = _design_geometry_table({"model": {"design_geometry": g}})
    assert "<th>sv_swing_arm_mm</th><td>&minus;∞</td>" in html
    monkeypatch.setattr(metrics, "design_metrics", real)
    assert "infinite" not in run_meta(m, seq)["model"]["design_geometry"]
