"""Checks of a user's model (issue 26, item 4): errors for what cannot be right (side against
the geometry and coordinates in metres: tests/bad_inputs/), warnings for what is suspicious
(rotational rates that look like N*m/deg, a wheel radius that disagrees with the wheel centre's
height, a joint far from the rest of its body), did-you-mean on names, a bushing type name for
an anti-roll bar's pivot_stiffness, a sequence's model path relative to the sequence file.
None of them fires on a bundled model."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from virtual_kc.errors import ConfigError
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc.resources import bundled_names
from virtual_kc import LoadCase, solve

from test_study_axle import MY_AXLE, MY_CORNER

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
DW = (REPO / "config" / "double_wishbone.yaml").read_text()
AXLE = (REPO / "config" / "double_wishbone_axle.yaml").read_text().replace(
    "double_wishbone.yaml", str(REPO / "config" / "double_wishbone.yaml"))


@pytest.mark.parametrize("name", bundled_names("config"))
def test_no_check_fires_on_a_bundled_model(name):
    assert load_model(name).load_warnings == ()


def test_no_check_fires_on_our_own_models(tmp_path):
    (tmp_path / "my_wishbone.yaml").write_text(MY_CORNER)
    (tmp_path / "front_of_my_car.yaml").write_text(MY_AXLE)
    assert load_model(tmp_path / "my_wishbone.yaml").load_warnings == ()
    assert load_model(tmp_path / "front_of_my_car.yaml").load_warnings == ()


def _rates_in_Nm(text: str) -> str:
    """The paper's bushing types with their rotational rates in N*m/deg (the user's slip)."""
    return re.sub(r"(\n    r[xyz]: )(\d+)", lambda m: f"{m.group(1)}{int(m.group(2)) / 1000:g}", text)


def test_rotational_rates_in_Nm_per_deg_are_a_warning_naming_the_type():
    m = model_from_text(_rates_in_Nm(DW), "slip.yaml")
    w = m.load_warnings
    assert len(w) == 2, w
    assert w[0].startswith("slip.yaml:") and "bushing_types.chassis_side: found the bushing type 'chassis_side'" in w[0]
    assert "30 N*mm/deg against 3000 N/mm" in w[0] and "N*m/deg" in w[0]
    assert "bushing_types.wheel_side" in w[1]
    # inline stiffness too
    inline = DW.replace("UAFc: {connects: [chassis, upper_arm], at: UAFc, stiffness: chassis_side}",
                        "UAFc: {connects: [chassis, upper_arm], at: UAFc, stiffness: "
                        "{x: 1000, y: 2000, z: 3000, rx: 1.5, ry: 30, rz: 30}}")
    w = model_from_text(inline, "inline.yaml").load_warnings
    assert len(w) == 1 and "bushings.UAFc.stiffness: found the bushing 'UAFc'" in w[0], w


def test_wheel_radius_against_the_wheel_centre_height_is_a_warning():
    assert model_from_text(DW.replace("radius_mm: 320", "radius_mm: 345"), "ok.yaml").load_warnings == ()  # 7 %
    w = model_from_text(DW.replace("radius_mm: 320", "radius_mm: 400"), "r.yaml").load_warnings
    assert len(w) == 1 and "wheel.radius_mm: found radius_mm: 400 with the wheel centre 'WC' 320 mm above" in w[0], w
    # the case: the wheel centre 31.7 mm above the contact patch (a slip in WC's Z)
    low = DW.replace("WC:   [0, 750, 320]", "WC:   [0, 750, 31.7]")
    w = model_from_text(low, "low.yaml").load_warnings
    assert any("31.7 mm above the contact patch 'CP' (90% off)" in x for x in w), w


def test_a_drop_link_on_the_other_corners_arm_is_a_warning():
    wrong = AXLE.replace("- {to: ARB_link_R, body: lower_arm_R}", "- {to: ARB_link_R, body: lower_arm_L}")
    w = model_from_text(wrong, "wrong.yaml").load_warnings
    assert len(w) == 1, w
    assert "anti_roll_bars.front_bar.drop_links[1].body" in w[0] and "'lower_arm_L', 822 mm" in w[0]
    assert model_from_text(AXLE, "right.yaml").load_warnings == ()


def test_warnings_show_in_the_run_and_validate(tmp_path):
    p = tmp_path / "slip.yaml"
    p.write_text(_rates_in_Nm(DW))
    out = subprocess.run([str(BIN / "virtual-kc"), "run", "--sequence", "lateral", "--model", str(p), "--out",
                          str(tmp_path / "run"), "--no-mcap", "--no-rerun"], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.count("note: model warning: ") == 2 and "bushing_types.chassis_side" in out.stdout
    notes = json.loads((tmp_path / "run" / "summary.json").read_text())["notes"]
    assert sum(n.startswith("model warning: ") for n in notes) == 2
    html = (tmp_path / "run" / "report.html").read_text()
    assert "model warning: " in html and "bushing_types.chassis_side" in html
    v = subprocess.run([str(BIN / "virtual-kc"), "validate", str(p)], capture_output=True, text=True, timeout=120)
    assert v.returncode == 0 and v.stdout.count("  warning: ") == 2, v.stdout + v.stderr


def test_side_against_the_wheel_centre_is_an_error():
    several = DW
    m = model_from_text(several, "ok.yaml")
    assert m.side == "left"
    with pytest.raises(ConfigError, match=r"r\.yaml:\d+: side: found side: right with the wheel centre 'WC' at "
                                          r"Y = 750 mm .*expected side: left"):
        model_from_text(several.replace("side: left", "side: right"), "r.yaml")
    # the mirrored right-hand file is fine
    assert load_model("macpherson_right.yaml").side == "right"


def test_did_you_mean_on_names():
    with pytest.raises(ConfigError, match=r"steering_axis\[0\]: found the unknown hardpoint 'uaw'.*did you mean 'UAW'"):
        model_from_text(DW.replace("steering_axis: [UAW, LAW]", "steering_axis: [uaw, LAW]"), "t.yaml")
    with pytest.raises(ConfigError, match=r"drop_links\[0\]\.body: .*did you mean 'lower_arm_L'"):
        model_from_text(AXLE.replace("body: lower_arm_L}", "body: lower_arm_l}"), "t.yaml")


def test_pivot_stiffness_takes_a_bushing_type_name():
    inline = AXLE.replace("    rate_Nm_per_deg: 20",
                          "    rate_Nm_per_deg: 20\n    pivot_stiffness: {x: 20000, y: 5000, z: 20000, rx: 500, "
                          "ry: 0, rz: 500}")
    named = AXLE.replace("anti_roll_bars:", "bushing_types:\n  bar_mount: {x: 20000, y: 5000, z: 20000, rx: 500, "
                         "ry: 0, rz: 500}\n\nanti_roll_bars:").replace(
        "    rate_Nm_per_deg: 20", "    rate_Nm_per_deg: 20\n    pivot_stiffness: bar_mount")
    a, b, c = (model_from_text(t, "x.yaml") for t in (inline, named, AXLE))
    ra, rb, rc = (solve(m, LoadCase(wheel_travel_mm={"front_left": 10.0, "front_right": -10.0})) for m in (a, b, c))
    assert ra.converged and rb.converged
    np.testing.assert_array_equal(ra.x, rb.x)  # the same bar
    assert np.abs(ra.x - rc.x).max() > 1e-3  # and not the default (rigid) pivots
    with pytest.raises(ConfigError, match=r"pivot_stiffness: found the unknown bushing type 'bar_mout'.*"
                                          r"did you mean 'bar_mount'"):
        model_from_text(named.replace("pivot_stiffness: bar_mount", "pivot_stiffness: bar_mout"), "x.yaml")


def test_a_sequences_model_is_relative_to_the_sequence_file(tmp_path, monkeypatch):
    seq_dir = tmp_path / "project" / "sequences"
    seq_dir.mkdir(parents=True)
    (seq_dir / "my_corner.yaml").write_text(MY_CORNER)
    text = (REPO / "test_sequences" / "lateral.yaml").read_text()
    text = re.sub(r"(?m)^model:.*$", "model: my_corner.yaml", text)
    (seq_dir / "lateral_mine.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)  # not the sequence's folder
    s = load_sequence(str(seq_dir / "lateral_mine.yaml"))
    assert Path(s.model_path) == seq_dir / "my_corner.yaml"
    assert s.load_model().name == "my_wishbone"


def test_a_missing_ball_joint_is_a_near_mechanism_warning_naming_the_motion():
    no_law = DW.replace("  LAW:  {connects: [lower_arm, upright], at: LAW, stiffness: wheel_side}\n", "")
    w = model_from_text(no_law, "no_law.yaml").load_warnings
    assert len(w) == 1, w
    assert w[0].startswith("no_law.yaml:") and "bushings: found a near-mechanism at the design position" in w[0]
    k = float(re.search(r"yields ([0-9.e-]+) N/mm", w[0]).group(1))
    assert k < 0.2  # against 32 N/mm with the joint (the spring's wheel rate)
    assert "upright rotation about x" in w[0] and "is one missing?" in w[0]
    # the same corner in an axle: its corner file carries the warning, once
    axle = AXLE.replace(str(REPO / "config" / "double_wishbone.yaml"), "no_law.yaml")
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "no_law.yaml").write_text(no_law)
        (Path(d) / "axle.yaml").write_text(axle)
        wa = load_model(Path(d) / "axle.yaml").load_warnings
    assert len(wa) == 1 and "no_law.yaml" in wa[0] and "near-mechanism" in wa[0], wa


def test_modes_flag_a_buckled_state_a_negative_eigenvalue_and_a_large_shift(tmp_path):
    """A spring of 10 N/mm without preload under the default 4709 N: the corner sinks 361 mm and
    tilts 23 deg, with a divergent direction; `virtual-kc modes` says so (exit 0: the modes are
    computed) and summary.json's checks.n_warnings is not 0. The bundled corner gets none."""
    soft = DW.replace("axial: {type: linear, rate: 60}", "axial: {type: linear, rate: 10}").replace(
        "preload: {force_N: 7200}", "preload: {force_N: 0}")
    p = tmp_path / "soft_corner.yaml"
    p.write_text(soft)
    for model, out, n in ((str(p), tmp_path / "soft", 3), ("double_wishbone.yaml", tmp_path / "paper", 0)):
        r = subprocess.run([str(BIN / "virtual-kc"), "modes", "--model", model, "--out", str(out), "--no-rerun"],
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout + r.stderr
        checks = json.loads((out / "summary.json").read_text())["checks"]
        assert checks["n_warnings"] == n == r.stdout.count("  warning: "), r.stdout
        html = (out / "report.html").read_text()
        assert html.count("<b>Warning:</b>") == n
    soft_checks = json.loads((tmp_path / "soft" / "summary.json").read_text())["checks"]
    assert soft_checks["max_tilt_deg"] > 20 and soft_checks["max_wheel_centre_offset_mm"] > 300
    assert soft_checks["negative_eigenvalues"] == 1 and soft_checks["nonsymmetric_shift"] > 1.0
    paper = json.loads((tmp_path / "paper" / "summary.json").read_text())["checks"]
    assert paper["max_tilt_deg"] < 2 and paper["negative_eigenvalues"] == 0 and paper["nonsymmetric_shift"] < 0.01


@pytest.mark.parametrize("old, new, hint", [
    ("rod_rate_scale: {rod: spring}", "rod_rate_scale: {rod: sprng}", "did you mean 'spring'?"),
    ("bushing_scale: {group: chassis,", "bushing_scale: {group: chasis,", "did you mean 'chassis'?"),
])
def test_a_sequence_parameter_on_a_misspelt_element_gets_a_did_you_mean(tmp_path, old, new, hint):
    from virtual_kc.kc.sequence_file import sequence_from_text
    text = (REPO / "test_sequences" / "sensitivity.yaml").read_text()
    assert old in text
    seq = sequence_from_text(text.replace(old, new), str(tmp_path / "s.yaml"))
    with pytest.raises(ConfigError, match=re.escape(hint)):
        seq.check_model(load_model("double_wishbone.yaml"))


def test_a_failure_at_step_0_names_the_near_mechanism(tmp_path):
    """A corner written here without its lower ball joint fails the static step of lateral; the
    FAILED line names the soft motion, not only the force balance that could not be met."""
    import subprocess
    import sys

    from test_spin_axis import corner_text
    text = corner_text().replace("  low_ball: {connects: [bottom_link, knuckle], at: low_ball, orientation_deg: "
                                 "[0, 0, 0.0], stiffness: ball}\n", "")
    assert "low_ball: {connects" not in text
    (tmp_path / "no_ball.yaml").write_text(text)
    r = subprocess.run([sys.executable, "-c", "import sys; from virtual_kc.cli import main; sys.exit(main())", "run",
                        "--sequence", "lateral", "--model", str(tmp_path / "no_ball.yaml"), "--out",
                        str(tmp_path / "run"), "--no-rerun", "--no-plots", "--no-mcap"],
                       capture_output=True, text=True, timeout=300)
    failed = [ln for ln in r.stdout.splitlines() if "FAILED step 0" in ln]
    assert r.returncode == 1 and failed, r.stdout + r.stderr
    assert "likely cause: a near-mechanism at the design position" in failed[0] and "knuckle" in failed[0], failed
