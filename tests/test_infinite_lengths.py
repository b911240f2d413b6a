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


def _parallel_arms(caster: bool) -> str:
    """The paper's double wishbone with both pivot axes along X and the arms parallel in front view
    (upper 260 mm, lower 400 mm: unequal lengths, so only the instant centre is at infinity); without
    caster the ball joints share their X."""
    from pathlib import Path
    t = (Path(__file__).resolve().parents[1] / "config" / "double_wishbone.yaml").read_text()
    z = 240 - 400 * 30 / 260  # the lower arm's outer end: the upper arm's slope, -30 mm per 260 mm
    x_u, x_l = (-30, 30) if caster else (0, 0)
    for a, b in {"UARc: [-180, 420, 470]": "UARc: [-180, 400, 480]", "UAW:  [-30, 660, 450]": f"UAW:  [{x_u}, 660, 450]",
                 "LAFc: [0, 300, 210]": "LAFc: [0, 300, 240]", "LARc: [-300, 350, 220]": "LARc: [-300, 300, 240]",
                 "LAW:  [30, 700, 200]": f"LAW:  [{x_l}, 700, {z!r}]"}.items():
        assert a in t
        t = t.replace(a, b)
    return t


def test_parallel_arms_have_their_instant_centre_at_infinity_with_rigid_links():
    """Issue 26: arms parallel in front view. With rigid links (analysis.metrics.kinematic_model)
    and no caster the front-view instant centre is at infinity, as the hand construction has it:
    null in design_geometry.kinematic, "∞" in the report. The rig-measured value is finite: the
    paper's soft bushings (x 1000 N/mm) turn the upright under the bump force (11.6 m here).
    With caster, bump steer turns the upright about the inclined kingpin, whose X component is a
    real front-view rotation: the rigid-link swing arm is finite (7.2 m), not noise."""
    from virtual_kc.model.loading import model_from_text
    from virtual_kc.report.run_report import _design_geometry_table

    seq = load_sequence("bounce")
    m = model_from_text(_parallel_arms(caster=False), "my_parallel_arms.yaml")
    g = run_meta(m, seq)["model"]["design_geometry"]
    assert g["kinematic"]["fv_swing_arm_mm"] is None and "fv_swing_arm_mm" in g["kinematic_infinite"]
    assert 5_000 < abs(g["values"]["fv_swing_arm_mm"]) < 50_000  # elastic: finite, long
    assert g["kinematic"]["sv_swing_arm_mm"] is not None
    html_table = _design_geometry_table({"model": {"design_geometry": g}})
    assert "rigid links" in html_table and html_table.count("∞") >= 1
    kin = metrics.kinematic_design_metrics(m)
    assert abs(kin["fv_swing_arm_mm"]) == metrics.MAX_LENGTH_mm
    with_caster = metrics.kinematic_design_metrics(model_from_text(_parallel_arms(caster=True), "caster.yaml"))
    assert 3_000 < abs(with_caster["fv_swing_arm_mm"]) < 20_000


def test_rigid_link_instant_centres_converge_on_a_bundled_model():
    """The rigid-link limit is a limit: 1e4, 1e6 and 1e8 times stiffer converge (1e6 against 1e8 to
    1e-4 relative) on the paper's double wishbone. Its soft bushings move the instant centres a lot:
    the roll centre is 24.8 mm high as the rig measures it, -2.2 mm with rigid links."""
    m = load_model("double_wishbone.yaml")
    a = metrics.kinematic_design_metrics(m)
    b = metrics.design_metrics(m.with_translational_scale(1e8).with_rod_axial_scale(1e8, "trackrod"))
    for k in metrics.BUMP_CHANNELS:
        assert a[k] == pytest.approx(b[k], rel=1e-4), k
    c = metrics.design_metrics(m.with_translational_scale(1e4).with_rod_axial_scale(1e4, "trackrod"))
    for k in metrics.BUMP_CHANNELS:  # 1e4 is already close; 1e6 closer still
        assert abs(c[k] - b[k]) > abs(a[k] - b[k]) or a[k] == b[k], k
    assert a["roll_centre_height_mm"] == pytest.approx(-2.2035, abs=1e-3)
    assert metrics.design_metrics(m)["roll_centre_height_mm"] == pytest.approx(24.8438, abs=1e-3)
