"""Issue 30, item 3: ``alignment:`` sets the design toe and camber of a declared spin axis, on a
corner written here (tests/test_spin_axis.py's own SLA corner, not a bundled file) and on the
bundled aligned model."""
from __future__ import annotations


import numpy as np
import pytest

from test_spin_axis import corner_text
from virtual_kc import LoadCase, solve
from virtual_kc.apps.run import run_sequence
from virtual_kc.errors import ConfigError
from virtual_kc.model.loading import load_model, model_from_text

ANGLES = ", static_camber_deg: -2.0, static_toe_deg: 0.3"


def _aligned(block, wheel_extra=ANGLES, **kw):
    return model_from_text(corner_text(wheel_extra, **kw) + block, "my_sla_corner.yaml")


def _design_angles(m):
    ch = solve(m, LoadCase.zero()).channels
    return ch["toe_deg"], ch["camber_deg"]


@pytest.mark.parametrize("toe, camber", [(0.12, -1.25), (-0.2, -2.6), (0.3, -0.5)])
def test_design_toe_and_camber_equal_the_targets(toe, camber):
    m = _aligned(f"alignment: {{toe_deg: {toe}, camber_deg: {camber}}}\n")
    t, c = _design_angles(m)
    assert abs(t - toe) <= 1e-6 and abs(c - camber) <= 1e-6
    r = solve(m, LoadCase.zero())
    assert float(np.max(np.abs(r.x))) <= 1e-9  # the adjusted geometry is strain-free: the design state is U = 0


def test_spin_axis_by_hardpoint_and_a_declared_shim():
    """A spin axis given by a carrier point turns with the carrier; a shim at the lower joint along X
    (turning about the upper one) reaches the camber too."""
    extra = {"hub_out": (5, 860, 330)}
    m = _aligned("alignment: {toe_deg: -0.1, camber_deg: -1.0, camber_shim: {joint: low_ball, direction: [0, 1, 0]}}\n",
                 ", spin_axis: hub_out", extra_points=extra)
    t, c = _design_angles(m)
    assert abs(t + 0.1) <= 1e-6 and abs(c + 1.0) <= 1e-6
    assert "hub_out" in m.source_text.split("aligned")[0] or "hub_out: [" in m.source_text
    plain = model_from_text(corner_text(", spin_axis: hub_out", extra_points=extra), "plain.yaml")
    assert not np.allclose(m.hardpoints["hub_out"], plain.hardpoints["hub_out"])
    assert np.array_equal(m.hardpoints["top_ball"], plain.hardpoints["top_ball"])  # the pivot stays
    assert not np.array_equal(m.hardpoints["low_ball"], plain.hardpoints["low_ball"])  # the shimmed joint moves


def test_toe_is_set_by_the_trackrod_length():
    """Toe alone: the carrier turns about its steering axis, the ball joints stay, the trackrod's
    outer point moves nearly along the trackrod and its length changes."""
    plain = model_from_text(corner_text(ANGLES), "plain.yaml")
    m = _aligned("alignment: {toe_deg: 0.0}\n")
    assert _design_angles(m)[0] == pytest.approx(0.0, abs=1e-6)
    for p in ("top_ball", "low_ball"):
        assert np.array_equal(m.hardpoints[p], plain.hardpoints[p])
    dp = m.hardpoints["tie_out"] - plain.hardpoints["tie_out"]
    rod = plain.hardpoints["tie_out"] - plain.hardpoints["tie_in"]
    along = abs(dp @ rod) / np.linalg.norm(rod) / np.linalg.norm(dp)
    assert along > 0.9  # to first order along the trackrod
    assert m.spring_rod("tie").length_mm != pytest.approx(plain.spring_rod("tie").length_mm, abs=0.05)


def test_aligned_text_reloads_to_the_same_model(tmp_path):
    """The adjusted hardpoints are in the model's text, which the run folder's model.yaml is; it
    reloads to the same hardpoints (the alignment then changes nothing)."""
    m = _aligned("alignment: {toe_deg: 0.12, camber_deg: -1.25}\n")
    out = run_sequence("bounce", model=m, out_dir=tmp_path / "b", mcap=False, rerun=None, progress=False,
                       plots=False)
    assert out.exit_code == 0
    text = (tmp_path / "b" / "model.yaml").read_text()
    assert "# aligned (was [" in text and "static_toe_deg: 0.12" in text.replace("0.1199999999", "0.12")[:100000]
    m2 = load_model(tmp_path / "b" / "model.yaml")
    for k in m.hardpoints:
        assert np.array_equal(m2.hardpoints[k], m.hardpoints[k]), k
    assert _design_angles(m2)[0] == pytest.approx(0.12, abs=1e-6)


def test_bundled_aligned_model(tmp_path):
    """`virtual-kc run --sequence bounce --model double_wishbone_aligned.yaml` reports the aligned
    absolute toe and camber (summary.json's design geometry, the toe_deg / camber_deg channels)."""
    import json
    from virtual_kc.kc.rows import read_csv
    m = load_model("double_wishbone_aligned.yaml")
    t, c = _design_angles(m)
    assert abs(t - 0.1) <= 1e-6 and abs(c + 1.0) <= 1e-6
    out = run_sequence("bounce", model="double_wishbone_aligned.yaml", out_dir=tmp_path / "b", mcap=False,
                       rerun=None, progress=False, plots=False)
    assert out.exit_code == 0
    v = json.loads((tmp_path / "b" / "summary.json").read_text())["model"]["design_geometry"]["values"]
    assert abs(v["static_toe_deg"] - 0.1) <= 1e-6 and abs(v["static_camber_deg"] + 1.0) <= 1e-6
    plain = load_model("double_wishbone.yaml")
    assert m.spring_rod("trackrod").length_mm < plain.spring_rod("trackrod").length_mm - 1.0
    rows = [r for r in read_csv(tmp_path / "b" / "results.csv") if float(r["wheel_travel_mm"]) == 0.0]
    # the absolute channels are the aligned static angles plus their changes
    assert rows and all(abs(float(r["toe_deg"]) - float(r["dToe_deg"]) - 0.1) < 1e-9 for r in rows)
    assert all(abs(float(r["camber_deg"]) - float(r["dCamber_deg"]) + 1.0) < 1e-9 for r in rows)


@pytest.mark.parametrize("block, extra, words", [
    ("alignment: {toe_deg: 0.1}\n", "", ("alignment", "spin axis")),
    ("alignment: {toe: 0.1}\n", ANGLES, ("alignment", "toe")),
    ("alignment: {}\n", ANGLES, ("alignment", "neither")),
    ("alignment: {toe_deg: 25}\n", ANGLES, ("alignment.toe_deg",)),
    ("alignment: {camber_deg: -1, camber_shim: {joint: coil_top}}\n", ANGLES, ("camber_shim.joint", "coil_top")),
    ("alignment: {camber_deg: -1, camber_shim: {direction: [0, 0, 0]}}\n", ANGLES, ("direction", "zero")),
    ("alignment: {camber_deg: 'minus one'}\n", ANGLES, ("alignment.camber_deg",)),
])
def test_bad_alignment_input_names_file_and_field(block, extra, words):
    with pytest.raises(ConfigError) as e:
        model_from_text(corner_text(extra) + block, "my_sla_corner.yaml")
    text = str(e.value)
    assert "my_sla_corner.yaml" in text
    for w in words:
        assert w in text, text
