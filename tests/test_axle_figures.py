"""Issue 30, item 2: the axle figures under their rig names and the wheel rate and roll stiffness
broken down by element, on an axle written here (its own corner, tests/test_spin_axis.py, and a
bar of its own; the file is not named "axle") and on the bundled paper axle."""
from __future__ import annotations

import json
import math

import pytest

from test_spin_axis import corner_text
from virtual_kc import LoadCase, solve
from virtual_kc.analysis.breakdown import design_breakdown
from virtual_kc.apps.run import run_sequence
from virtual_kc.analysis.line_fit import linear_fit
from virtual_kc.kc.rows import read_csv
from virtual_kc.model.loading import load_model
from virtual_kc.kc import axle_figures

BAR = """
hardpoints:
  bar_brg_L: [-230, 350, 270]
  bar_brg_R: [-230, -350, 270]
  bar_end_L: [-40, 540, 330]
  bar_end_R: [-40, -540, 330]
  bar_drop_L: [-40, 540, 205]
  bar_drop_R: [-40, -540, 205]
anti_roll_bars:
  my_bar:
    pivots: [bar_brg_L, bar_brg_R]
    arm_ends: [bar_end_L, bar_end_R]
    drop_links:
      - {to: bar_drop_L, body: bottom_link_L}
      - {to: bar_drop_R, body: bottom_link_R}
    rate_Nm_per_deg: 15
"""


def _write(d, vehicle_wheelbase=2750):
    (d / "sla.yaml").write_text(corner_text())
    f = d / "front_of_my_car.yaml"
    f.write_text("name: front_of_my_car\nunits: {length: mm, force: N, moment: N*mm, angle: deg}\n"
                 "corners:\n  fl: {file: sla.yaml, suffix: _L}\n  fr: {file: sla.yaml, suffix: _R, mirror: true}\n"
                 f"vehicle: {{wheelbase_mm: {vehicle_wheelbase}, cg_height_mm: 540, brake_front_fraction: 0.65}}\n"
                 + BAR)
    return load_model(f)


@pytest.fixture(scope="module")
def mine(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("front"))


@pytest.fixture(scope="module")
def roll_run(mine, tmp_path_factory):
    d = tmp_path_factory.mktemp("roll")
    out = run_sequence("roll", model=mine, out_dir=d / "r", mcap=False, rerun=None, progress=False)
    assert out.exit_code == 0
    return d / "r"


def _slope(rows, x, ys_weights, lo=-20.0, hi=20.0, inp="left.wheel_travel_mm"):
    sel = [r for r in rows if r["converged"] == "true" and lo - 1e-9 <= float(r[inp]) <= hi + 1e-9]
    xs = [float(r[x]) for r in sel]
    ys = [sum(w * float(r[c]) for c, w in ys_weights) for r in sel]
    return linear_fit(xs, ys)["slope"]


@pytest.mark.parametrize("motion", ["bounce", "roll"])
def test_energy_terms_sum_to_the_tangent_rate_unloaded(mine, motion):
    """At the design position without preload nothing is loaded: no preload geometry term, and
    the elements' energy terms alone sum to the exact tangent rate (1e-6 relative)."""
    b = design_breakdown(mine, motion, preload_factor=0.0)
    assert abs(b["energy_sum"] - b["total"]) <= 1e-6 * abs(b["total"])
    assert abs(b["preload_geometry"]) <= 1e-6 * abs(b["total"])
    assert math.fsum(list(b["groups"].values()) + [b["preload_geometry"]]) == pytest.approx(b["total"], rel=1e-12)
    assert b["groups"]["springs"] > 0 and b["groups"]["bushings (chassis)"] > 0
    if motion == "roll":
        assert b["groups"]["anti-roll bars"] > 0
    else:  # parallel bounce does not twist the bar
        assert abs(b["groups"]["anti-roll bars"]) <= 1e-9 * b["total"]


def test_breakdown_total_is_the_finite_difference_rate(mine):
    """The breakdown's total (preloaded) equals the central difference of the pad force over
    the contact patch's travel, solved at +-0.05 mm (1e-4 relative)."""
    b = design_breakdown(mine, "bounce", preload_factor=1.0)
    F, Z = [], []
    for s in (0.05, -0.05):
        r = solve(mine, LoadCase(wheel_travel_mm={w.name: s for w in mine.wheels}))
        F.append(float(r.details["act_force_N"][0][0]))
        Z.append(float(r.wheel_states["fl"].contact_patch_mm[2]))
    assert b["total"] == pytest.approx((F[0] - F[1]) / (Z[0] - Z[1]), rel=1e-4)
    assert abs(b["preload_geometry"]) > 1e-3 * b["total"]  # the preload does count here


def test_stiffer_bushings_take_a_larger_share(mine):
    """Scaling the chassis bushings up moves share from nothing else: their term grows."""
    a = design_breakdown(mine, "bounce", 0.0)["groups"]["bushings (chassis)"]
    b = design_breakdown(mine.with_bushing_scale(2.0, "chassis"), "bounce", 0.0)["groups"]["bushings (chassis)"]
    assert b > 1.2 * a


def test_roll_breakdown_in_summary_and_bar_share_matches_the_fit(roll_run):
    s = json.loads((roll_run / "summary.json").read_text())
    b = s["model"]["breakdown_design"]["roll_stiffness"]
    g = s["gradients"]
    assert b["groups"]["anti-roll bars"] == pytest.approx(g["my_bar.bar_roll_stiffness_Nm_per_deg"]["value"], rel=0.01)
    assert b["total"] == pytest.approx(g["roll_stiffness_Nm_per_deg"]["value"], rel=0.02)
    assert math.fsum(list(b["groups"].values()) + [b["preload_geometry"]]) == pytest.approx(b["total"], rel=1e-9)
    html = (roll_run / "report.html").read_text()
    assert "<h2>Axle figures</h2>" in html and "roll_stiffness by element" in html
    assert (roll_run / "plots" / "breakdown.png").stat().st_size > 5000


def test_axle_figures_signs_from_the_rows(roll_run, mine):
    """Each axle figure is the stated combination of the wheels' channels, fitted from the rows."""
    s = json.loads((roll_run / "summary.json").read_text())
    g = s["gradients"]
    rows = read_csv(roll_run / "results.csv")
    steer = _slope(rows, "roll_angle_deg", [("fl.dSteer_deg", 0.5), ("fr.dSteer_deg", 0.5)])
    assert g["axle_roll_steer_deg_per_deg"]["axle_position"] == "front"
    assert g["axle_roll_steer_deg_per_deg"]["value"] == pytest.approx(-steer, rel=1e-9)  # front: understeer = -steer
    # ISO steer against toe-in: a left wheel's toe-in is a steer to the right
    toe = g["fr.roll_steer_deg_per_deg"]["value"] - g["fl.roll_steer_deg_per_deg"]["value"]
    assert steer == pytest.approx(0.5 * toe, rel=1e-3)
    body = g["axle_roll_camber_body_deg_per_deg"]["value"]
    assert body == pytest.approx(0.5 * (g["fr.roll_camber_deg_per_deg"]["value"]
                                        - g["fl.roll_camber_deg_per_deg"]["value"]), rel=1e-9)
    assert g["axle_roll_camber_ground_deg_per_deg"]["value"] == pytest.approx(body + 1.0, rel=1e-12)
    tc = _slope(rows, "roll_angle_deg", [("fr.dTrack_cp_mm", 0.5), ("fl.dTrack_cp_mm", -0.5)])
    assert g["axle_roll_track_change_mm_per_deg"]["value"] == pytest.approx(tc, rel=1e-9)
    assert abs(tc) > 0.05


def test_rear_axle_flips_the_understeer_sign(mine):
    """A rear axle (contact patches behind mid-wheelbase: the bundled five-link rear axle) takes the
    mean ISO steer with the other sign: steering with the front wheels is understeer there."""
    rear = load_model("multilink_5link_axle.yaml")
    assert axle_figures.axle_position(rear) == "rear" and axle_figures.axle_position(mine) == "front"
    assert [w for _, w in axle_figures.terms("axle_roll_steer", rear)] == [0.5, 0.5]
    assert [w for _, w in axle_figures.terms("axle_lateral_steer", mine)] == [-0.5, -0.5]


def test_lateral_steer_per_axle(mine, tmp_path):
    """axle_lateral_steer: minus the mean ISO steer per kN of parallel Fy on a front axle."""
    out = run_sequence("lateral_parallel", model=mine, out_dir=tmp_path / "lat", mcap=False, rerun=None,
                       progress=False, plots=False)
    assert out.exit_code == 0
    g = json.loads((tmp_path / "lat" / "summary.json").read_text())["gradients"]
    rows = [r for r in read_csv(tmp_path / "lat" / "results.csv") if float(r["Fz_N"]) == 4709.0]
    steer = _slope(rows, "Fy_N", [("fl.dSteer_deg", 0.5), ("fr.dSteer_deg", 0.5)], -1000, 1000, inp="Fy_N")
    assert g["axle_lateral_steer_deg_per_kN"]["value"] == pytest.approx(-1000.0 * steer, rel=1e-9)
    assert g["axle_lateral_steer_deg_per_kN"]["value"] != 0.0


def test_paper_axle_breakdown():
    """The bundled paper axle: the bar's term equals the fitted bar share (298.6 N*m/deg, docs/axles.md)
    within 0.5 %, and the springs carry the largest share of the wheel rate."""
    m = load_model("double_wishbone_axle.yaml")
    roll = design_breakdown(m, "roll")
    assert roll["groups"]["anti-roll bars"] == pytest.approx(298.6, rel=5e-3)
    bounce = design_breakdown(m, "bounce")
    assert max(bounce["groups"], key=bounce["groups"].get) == "springs"


def test_the_ros_status_row_carries_every_axle_figure_channel(mine):
    """The figures reach the ROS status as the roll stiffness does: their channels are in each
    step's row (``virtual_kc/row``), from which the figure is fitted again."""
    from virtual_kc.kc.gradients import resolve_all
    from virtual_kc.kc.rows import row_of
    from virtual_kc.kc.runner import iter_steps
    from virtual_kc.kc.sequence_file import load_sequence
    from virtual_kc.sinks import ros_messages as rm
    seq = load_sequence("roll").thinned(5)
    specs = [s for r in seq.reports for s in resolve_all(r, seq, mine) if s.get("terms")]
    assert {s["name"] for s in specs} == {"axle_roll_steer", "axle_roll_camber_body", "axle_roll_camber_ground",
                                          "axle_roll_track_change"}
    step = next(s for s in iter_steps(mine, seq) if s.converged)
    msg = rm.status_message(step, stamp=0, row=row_of(step))
    row = {v.key: v.value for s in msg.status if s.name == rm.ROW_STATUS for v in s.values}
    for s in specs:
        for c, _ in s["terms"]:
            assert c in row and math.isfinite(float(row[c])), c
