"""Issue 26, items 2 and 3: sequences apply by what a model has (``requires:``), and trim
(``--set NAME=VALUE``, the ``design`` wheel load, the static-load warning).

Every check runs on models written here (a corner ``my_corner.yaml`` with its own hardpoints and
an axle ``front_of_my_car.yaml`` of two of them with its own bar), not only on bundled files.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from virtual_kc import cli
from virtual_kc.errors import ConfigError
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_text
from virtual_kc.model.loading import load_model
from virtual_kc.resources import resolve_resource

AXLE_SEQUENCES = ("roll", "bounce_parallel", "lateral_parallel", "lateral_opposed", "aligning_torque_parallel")


def _my_corner_text() -> str:
    """The paper's corner with hardpoints of its own: a wider track (+25 mm at the wheel), the
    upper arm's outer point 10 mm lower, and a softer spring preload."""
    text = resolve_resource("double_wishbone.yaml", "config").read_text(encoding="utf-8")
    subs = {"UAW:  [-30, 660, 450]": "UAW:  [-30, 685, 440]", "LAW:  [30, 700, 200]": "LAW:  [30, 725, 200]",
            "TRw:  [100, 660, 450]": "TRw:  [100, 685, 445]", "Sw:   [0, 600, 180]": "Sw:   [0, 625, 180]",
            "WC:   [0, 750, 320]": "WC:   [0, 775, 320]", "CP:   [0, 750, 0]": "CP:   [0, 775, 0]"}
    for a, b in subs.items():
        assert a in text, a
        text = text.replace(a, b)
    return text.replace("name: paper_double_wishbone_linear", "name: my_corner", 1)


AXLE = """
name: front_of_my_car
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  fl: {file: my_corner.yaml, suffix: _L}
  fr: {file: my_corner.yaml, mirror: true, suffix: _R}
hardpoints:
  bar_pivot_L: [-240, 320, 250]
  bar_pivot_R: [-240, -320, 250]
  bar_arm_L:   [-40, 540, 310]
  bar_arm_R:   [-40, -540, 310]
  bar_link_L:  [-40, 540, 205]
  bar_link_R:  [-40, -540, 205]
anti_roll_bars:
  my_bar:
    pivots: [bar_pivot_L, bar_pivot_R]
    arm_ends: [bar_arm_L, bar_arm_R]
    drop_links:
      - {to: bar_link_L, body: lower_arm_L}
      - {to: bar_link_R, body: lower_arm_R}
    rate_Nm_per_deg: 15
"""


@pytest.fixture(scope="module")
def my_car(tmp_path_factory):
    d = tmp_path_factory.mktemp("my_car")
    (d / "my_corner.yaml").write_text(_my_corner_text(), encoding="utf-8")
    (d / "front_of_my_car.yaml").write_text(AXLE, encoding="utf-8")
    return d


def _run(argv, capsys):
    rc = cli.main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


# ------------------------------------------------------------------------------------------------
# Item 2: requires
# ------------------------------------------------------------------------------------------------
def test_bundled_axle_sequences_declare_what_they_need_not_a_name():
    for name in AXLE_SEQUENCES:
        seq = load_sequence(name)
        assert seq.requires == ("left_right_wheels",) and not seq.applies_to, name
    # the paper's cases keep naming their models
    assert load_sequence("paper_load_cases").applies_to and not load_sequence("paper_load_cases").requires


def test_every_axle_sequence_runs_on_an_axle_not_named_axle(my_car):
    axle = load_model(my_car / "front_of_my_car.yaml")
    assert "axle" not in Path(axle.file).name and axle.left_right_wheels and axle.anti_roll_bars
    for name in AXLE_SEQUENCES:
        seq = load_sequence(name).thinned(3)
        assert seq.applies(axle) and not seq.missing(axle), name
        steps = list(iter_steps(axle, seq))
        assert steps and all(s.converged for s in steps), name


def test_roll_runs_from_the_command_line_on_my_axle(my_car, tmp_path, capsys):
    rc, out, err = _run(["run", "--sequence", "roll", "--model", str(my_car / "front_of_my_car.yaml"),
                         "--out", str(tmp_path / "run"), "--no-mcap", "--no-rerun", "--no-plots"], capsys)
    assert rc == 0, err
    g = json.loads((tmp_path / "run" / "summary.json").read_text())["gradients"]
    k = g["roll_stiffness_Nm_per_deg"]["value"]
    bar = g["my_bar.bar_roll_stiffness_Nm_per_deg"]["value"]
    assert k > 0 and 0 < bar < k  # the bar carries a part of the roll moment
    assert "roll_stiffness_Nm_per_deg" in out


def test_a_single_corner_gets_one_line_naming_what_it_lacks(my_car, tmp_path, capsys):
    corner = my_car / "my_corner.yaml"
    rc, out, err = _run(["run", "--sequence", "roll", "--model", str(corner), "--out", str(tmp_path / "r"),
                         "--no-mcap", "--no-rerun", "--no-plots"], capsys)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert "roll.yaml" in line and "requires.left_right_wheels" in line
    assert str(corner) in line and "1 wheel: wheel (left)" in line and "one left and one right wheel" in line
    assert not (tmp_path / "r").exists()  # refused before anything was written
    # validate says the same
    rc, out, err = _run(["validate", str(resolve_resource("roll.yaml", "test_sequences"))], capsys)
    assert rc == 0  # the sequence's own model is an axle
    with pytest.raises(ConfigError, match="requires.left_right_wheels"):
        load_sequence("lateral_opposed").check_model(load_model(corner))


def test_requires_rack_and_bar_and_bad_requirements(my_car):
    text = "name: t\nrequires: {rack: true, anti_roll_bar: true}\nphases: [{name: a, steps: [{Fz_N: 100}]}]\n"
    seq = sequence_from_text(text, "t.yaml")
    assert seq.requires == ("rack", "anti_roll_bar")
    assert seq.applies(load_model(my_car / "front_of_my_car.yaml"))
    corner = load_model(my_car / "my_corner.yaml")
    assert seq.missing(corner) == ("anti_roll_bar",)
    with pytest.raises(ConfigError) as e:
        seq.check_model(corner)
    assert e.value.field == "requires.anti_roll_bar" and e.value.line == 2 and "no anti-roll bar" in e.value.found
    rear = load_model("multilink_5link.yaml")  # no rack
    assert seq.missing(rear) == ("rack", "anti_roll_bar")
    with pytest.raises(ConfigError, match="requires.rack.*no bushing connected to the rack"):
        seq.check_model(rear)
    with pytest.raises(ConfigError, match="did you mean 'anti_roll_bar'"):
        sequence_from_text("name: t\nrequires: {anti_roll_bars: true}\nphases: [{name: a, steps: [{}]}]\n")
    with pytest.raises(ConfigError, match="requires.rack.*true"):
        sequence_from_text("name: t\nrequires: {rack: yes please}\nphases: [{name: a, steps: [{}]}]\n")
    # false: not required
    assert sequence_from_text("name: t\nrequires: {rack: false}\nphases: [{name: a, steps: [{}]}]\n").requires == ()


# ------------------------------------------------------------------------------------------------
# Item 3: --set, design, the static-load warning
# ------------------------------------------------------------------------------------------------
def _rows(run_dir):
    from virtual_kc.kc.rows import read_csv
    return read_csv(Path(run_dir) / "results.csv")


def test_set_overrides_a_base_value_and_a_sweep_bound(tmp_path, capsys):
    rc, out, err = _run(["run", "--sequence", "lateral", "--out", str(tmp_path / "run"), "--no-mcap", "--no-rerun",
                         "--set", "Fz_N=4367", "--set", "sweep.Fy_N.to=6000"], capsys)
    assert rc == 0, err
    rows = _rows(tmp_path / "run")
    assert {r["Fz_N"] for r in rows} == {"4367.0"}
    fy = [float(r["Fy_N"]) for r in rows if r["direction"] == "up"]
    assert fy[0] == -4000 and fy[-1] == 6000 and len(fy) == 17  # the same 17 points, to 6 kN
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["sequence"]["overrides"] == [{"name": "Fz_N", "value": "4367"}, {"name": "sweep.Fy_N.to", "value": "6000"}]
    assert s["static_load"]["source"] == "--set" and s["static_load"]["Fz_N"] == {"Fz_N": 4367.0}
    assert "static load Fz_N = 4367 N (set on the command line (--set))" in out
    report = (tmp_path / "run" / "report.html").read_text()
    assert "Fz_N=4367, sweep.Fy_N.to=6000" in report and "Fz_N = 4367 N" in report
    assert (tmp_path / "run" / "sequence.yaml").read_text().splitlines()[1] == "# run with --set Fz_N=4367"


def test_bad_set_names_and_values_are_one_clear_line(capsys, tmp_path):
    out = str(tmp_path / "x")
    cases = [("Fz=4000", "did you mean 'Fz_N'"), ("Fy_N=100", "did you mean 'sweep.Fy_N.to'"),
             ("sweep.Fx_N.to=5", "sweep.Fy_N.from, sweep.Fy_N.to"), ("sweep.Fy_N.to=lots", "a finite number in N"),
             ("Fz_N=desgin", "a finite number in N"), ("Fz_N", "expected NAME=VALUE"),
             ("Fz_N=2e6", "|value| <= 1e+06")]
    for arg, frag in cases:
        rc, _, err = _run(["run", "-s", "lateral", "--out", out, "--no-mcap", "--no-rerun", "--no-plots",
                           "--set", arg], capsys)
        assert rc == 2 and len(err.strip().splitlines()) == 1 and frag in err, (arg, err)
    assert not Path(out).exists()
    # design stands for Fz_N only
    seq = load_sequence("sensitivity")
    from virtual_kc.kc.trim import apply_overrides
    with pytest.raises(ConfigError, match="stands for the base Fz_N only"):
        apply_overrides(seq, [("spring_rate_scale", "design")])
    with pytest.raises(ConfigError, match=r"or design.*did you mean 'design'"):
        sequence_from_text("name: t\nbase: {Fz_N: desing}\nphases: [{name: a, steps: [{}]}]\n")


def test_design_is_the_load_the_springs_hold_at_zero_travel(tmp_path, capsys):
    """``--set Fz_N=design``: the static step under that force is the state the displacement-
    controlled solve at zero wheel travel finds (the same equilibrium, to 1e-6 mm), and the load
    is its pad force; the bundled 4709 N stands the paper's wheel 4.84 mm higher."""
    from virtual_kc import LoadCase, solve
    m = load_model("double_wishbone.yaml")
    ref = solve(m, LoadCase(wheel_travel_mm={"wheel": 0.0}))
    assert ref.converged
    rc, out, err = _run(["run", "--sequence", "lateral", "--out", str(tmp_path / "d"), "--no-mcap", "--no-rerun",
                         "--no-plots", "--set", "Fz_N=design"], capsys)
    assert rc == 0, err
    static = _rows(tmp_path / "d")[0]
    assert float(static["Fz_N"]) == pytest.approx(ref.channels["pad_force_N"], rel=1e-9)
    for k in ("dZ_mm", "dX_mm", "dCamber_deg", "dToe_deg", "spring.force_N"):
        assert float(static[k]) == pytest.approx(ref.channels[k], abs=1e-6), k
    s = json.loads((tmp_path / "d" / "summary.json").read_text())["static_load"]
    assert s["source"] == "design" and s["warning"] is None and abs(s["dZ_mm"]["the wheel"]) < 0.5
    assert 4400 < s["Fz_N"]["Fz_N"] < 4700  # the preload holds less than the paper's 4709 N
    assert "design: the load the spring preloads hold at zero wheel travel" in out
    # the bundled load: 4.84 mm in bump on the paper's model, under the 5 mm limit: no warning
    rows = [r for r in iter_steps(m, load_sequence("lateral")) if r.label == "static"]
    assert rows[0].channels["dZ_mm"] == pytest.approx(4.84, abs=0.01)


def test_design_in_a_sequence_file_on_my_axle_per_wheel(my_car, tmp_path, capsys):
    seq = tmp_path / "my_lateral.yaml"
    axle = str(my_car / "front_of_my_car.yaml")
    seq.write_text(f"name: my_lateral\nmodel: {axle}\nrequires: {{left_right_wheels: true}}\n"
                   "base: {Fz_N: design}\nphases:\n  - {name: static, steps: [{label: static}]}\n"
                   "  - {name: lateral, sweep: {Fy_N: {from: -1000, to: 1000, steps: 5}}}\n", encoding="utf-8")
    rc, out, err = _run(["run", "-s", str(seq), "--out", str(tmp_path / "run"), "--no-mcap",
                         "--no-rerun", "--no-plots"], capsys)
    assert rc == 0, err
    s = json.loads((tmp_path / "run" / "summary.json").read_text())["static_load"]
    loads = s["design_loads_N"]
    assert set(loads) == {"fl", "fr"} and loads["fl"] == pytest.approx(loads["fr"], rel=1e-9)
    assert s["warning"] is None and max(abs(v) for v in s["dZ_mm"].values()) < 0.5
    from virtual_kc import LoadCase, solve
    ref = solve(load_model(axle), LoadCase(wheel_travel_mm={"fl": 0.0, "fr": 0.0}))
    assert loads["fl"] == pytest.approx(ref.channels["fl.pad_force_N"], rel=1e-9)


def test_static_load_warning_names_the_wheel_and_the_option(tmp_path, capsys):
    """A rear corner under the bundled front-wheel load: the static step is 8.6 mm in bump; the
    run says so in its output, summary.json and the report, naming the option; with design it
    does not."""
    rc, out, err = _run(["run", "-s", "lateral", "-m", "integral_link.yaml", "--out", str(tmp_path / "w"),
                         "--no-mcap", "--no-rerun"], capsys)
    assert rc == 0, err
    s = json.loads((tmp_path / "w" / "summary.json").read_text())["static_load"]
    dz = s["dZ_mm"]["the wheel"]
    assert dz > 5
    text = f"the static load 4709 N puts the wheel {dz:.2f} mm in bump; `--set Fz_N=design` tests at design height"
    assert s["warning"] == text and f"  WARNING: {text}" in out.splitlines()
    assert "WARNING: " + text in (tmp_path / "w" / "report.html").read_text()
    assert "4709 N (the sequence&#x27;s base)" in (tmp_path / "w" / "report.html").read_text()
    rc, out, err = _run(["run", "-s", "lateral", "-m", "integral_link.yaml", "--out", str(tmp_path / "d"),
                         "--no-mcap", "--no-rerun", "--no-plots", "--set", "Fz_N=design"], capsys)
    assert rc == 0 and "WARNING" not in out


def test_the_warning_fires_only_where_the_static_step_is_off_design_height():
    """Over the bundled force sequences on the bundled corners: the warning fires exactly where
    the static step's |dZ| is over 5 mm (measured: the two rear corners, integral_link 8.60 mm and
    multilink_5link 6.20 mm, which carry the paper's front-wheel load), never on the paper's model
    (4.84 mm) nor the McPherson (0.89 mm) nor in displacement control."""
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    fired = {}
    for mname in ("double_wishbone.yaml", "macpherson.yaml", "integral_link.yaml", "multilink_5link.yaml",
                  "pushrod_double_wishbone.yaml"):
        m = load_model(mname)
        for sname in ("lateral", "longitudinal_braking", "aligning_torque", "bounce"):
            seq = load_sequence(sname).thinned(3)
            rows = [row_of(s) for s in iter_steps(m, seq)]
            s = summary_from_rows(rows, run_meta(m, seq))
            if sname == "bounce":
                assert "static_load" not in s
                continue
            sl = s["static_load"]
            assert (sl["warning"] is not None) == (abs(sl["dZ_mm"]["the wheel"]) > 5.0)
            if sl["warning"]:
                fired.setdefault(mname, round(sl["dZ_mm"]["the wheel"], 2))
    assert fired == {"integral_link.yaml": pytest.approx(8.60, abs=0.01),
                     "multilink_5link.yaml": pytest.approx(6.20, abs=0.01)}


def test_study_set_applies_to_the_sequences_that_have_the_name():
    from virtual_kc.study.spec import load_study, study_from_source
    st = load_study("hardpoint_tolerance", overrides=[("Fz_N", "4367")])
    seqs = [e.sequence for e in st.evaluations]
    held = [s for s in seqs if "Fz_N" in s.base]
    assert held and all(s.base["Fz_N"] == 4367.0 for s in held)
    assert st.source.overrides == (("Fz_N", "4367"),)
    again = study_from_source(st.source)  # what a worker rebuilds
    assert [e.sequence.base.get("Fz_N") for e in again.evaluations] == [s.base.get("Fz_N") for s in seqs]
    assert st.source.digest != load_study("hardpoint_tolerance").source.digest
    with pytest.raises(ConfigError, match="no sequence of the study has.*did you mean 'Fz_N'"):
        load_study("hardpoint_tolerance", overrides=[("Fz_n", "4367")])
    d = load_study("hardpoint_tolerance", overrides=[("Fz_N", "design")])
    dz = [e.sequence.base["Fz_N"] for e in d.evaluations if "Fz_N" in e.sequence.base]
    assert dz and all(4400 < v < 4700 for v in dz)


def test_rig_takes_set_as_option_and_parameter():
    pytest.importorskip("rcl_interfaces")
    from virtual_kc.ros.rig import BadInput, build_parser, settings
    s = settings(build_parser().parse_args(["--sequence", "lateral", "--set", "Fz_N=4367",
                                            "--set", "sweep.Fy_N.to=6000"]))
    assert s["set"] == "Fz_N=4367 sweep.Fy_N.to=6000"
    with pytest.raises(BadInput, match="live rig has none"):
        settings(build_parser().parse_args(["--live", "--set", "Fz_N=1"]))


@pytest.mark.ros
def test_the_rig_runs_with_set_and_prints_what_run_prints(tmp_path, ros_env):
    """``rig --set``: the override reaches the run (rows, summary.json), the ROS parameter
    ``set`` says it, and the rig ends with the lines `virtual-kc run` prints: the static load,
    every gradient with its unit and R², the run folder (issue 26, item 8)."""
    import os
    import subprocess
    import sys
    run_dir = tmp_path / "run"
    ns = f"/trim_{os.getpid()}"
    rig = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", "--sequence", "lateral.yaml", "--out", str(run_dir),
                          "--no-rerun", "--no-mcap", "--ros-args", "-p",
                          "set:=Fz_N=design sweep.Fy_N.to=3000", "-r", f"__ns:={ns}"],
                         env=ros_env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
    assert rig.returncode == 0, rig.stderr[-3000:]
    s = json.loads((run_dir / "summary.json").read_text())
    # the ROS parameter, entries separated by a space (the option: test_rig_takes_set_as_option...)
    assert s["sequence"]["overrides"] == [{"name": "Fz_N", "value": "design"},
                                          {"name": "sweep.Fy_N.to", "value": "3000"}]
    assert s["static_load"]["source"] == "design"
    lines = rig.stdout.splitlines()
    for key, g in s["gradients"].items():
        assert f"  {key} = {g['value']:.4g} {g['unit']} (R2 {g['r2']:.5f}, {g['n_points']} points)" in lines, key
    assert any(ln.startswith("  static load Fz_N = 4537.13 N (design") for ln in lines), lines
    assert f"  -> {run_dir}" in lines


def test_design_on_an_axle_of_two_different_corners_is_per_wheel(my_car, tmp_path):
    """Left my corner, right the paper's mirrored: their springs hold different loads at design
    height, so ``design`` gives each wheel its own ``<wheel>.Fz_N``, and both static wheels stand
    at design height (the state of zero pad travel, to 1e-6 mm)."""
    from virtual_kc.kc.rows import row_of, summary_from_rows
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import resolve_design
    from virtual_kc.kc.trim import apply_overrides
    from virtual_kc import LoadCase, solve
    mixed = my_car / "mixed_front.yaml"
    mixed.write_text("name: mixed_front\nunits: {length: mm, force: N, moment: N*mm, angle: deg}\ncorners:\n"
                     "  fl: {file: my_corner.yaml, suffix: _L}\n"
                     "  fr: {file: double_wishbone.yaml, mirror: true, suffix: _R}\n", encoding="utf-8")
    m = load_model(mixed)
    seq = resolve_design(apply_overrides(load_sequence("lateral_parallel").thinned(3), [("Fz_N", "design")]), m)
    assert "Fz_N" not in seq.base and set(seq.design_loads) == {"fl", "fr"}
    assert abs(seq.base["fl.Fz_N"] - seq.base["fr.Fz_N"]) > 1.0
    assert seq.inputs[:3] == ("Fy_N", "fl.Fz_N", "fr.Fz_N")
    ref = solve(m, LoadCase(wheel_travel_mm={"fl": 0.0, "fr": 0.0}))
    rows = [row_of(s) for s in iter_steps(m, seq)]
    static = rows[0]
    for w in ("fl", "fr"):
        assert seq.base[f"{w}.Fz_N"] == pytest.approx(ref.channels[f"{w}.pad_force_N"], rel=1e-12)
        assert float(static[f"{w}.dZ_mm"]) == pytest.approx(ref.channels[f"{w}.dZ_mm"], abs=1e-6)
    s = summary_from_rows(rows, run_meta(m, seq))["static_load"]
    assert s["source"] == "design" and s["Fz_N"] == {"fl.Fz_N": seq.base["fl.Fz_N"], "fr.Fz_N": seq.base["fr.Fz_N"]}


def test_a_study_with_set_has_the_nominal_of_the_plain_run_with_set(tmp_path):
    from virtual_kc.apps.run import run_sequence
    from virtual_kc.study.engine import run_study
    study = tmp_path / "trim_study.yaml"
    study.write_text("name: trim_study\nmodel: double_wishbone.yaml\nevaluate:\n"
                     "  - sequence: lateral\n    responses: [lateral_steer, lateral_camber]\n"
                     "factors:\n  - {hardpoint: LAW, axis: x, values_mm: [-0.5, 0.0, 0.5]}\n"
                     "design:\n  type: full_factorial\n", encoding="utf-8")
    sets = [("Fz_N", "design"), ("sweep.Fy_N.to", "3000")]
    out = run_study(str(study), backend="serial", out_dir=tmp_path / "s", progress=False, report=True, overrides=sets)
    plain = run_sequence("lateral", out_dir=tmp_path / "r", mcap=False, rerun=None, plots=False, progress=False,
                         overrides=sets)
    for key in ("lateral_steer_deg_per_kN", "lateral_camber_deg_per_kN"):
        assert abs(out.summary["nominal"]["responses"][key] - plain.summary["gradients"][key]["value"]) <= 1e-9
    untrimmed = run_sequence("lateral", out_dir=tmp_path / "u", mcap=False, rerun=None, plots=False, progress=False)
    assert abs(untrimmed.summary["gradients"]["lateral_steer_deg_per_kN"]["value"]
               - plain.summary["gradients"]["lateral_steer_deg_per_kN"]["value"]) > 1e-6  # the trim changed it
    assert out.summary["overrides"] == [{"name": "Fz_N", "value": "design"}, {"name": "sweep.Fy_N.to", "value": "3000"}]
    assert "Fz_N=design, sweep.Fy_N.to=3000" in (tmp_path / "s" / "report.html").read_text()
    assert (tmp_path / "s" / "study.yaml").read_text().startswith("# run with --set Fz_N=design\n")
    from virtual_kc.study.engine import StudyOutputError
    with pytest.raises(StudyOutputError, match="another study"):  # a resume with other trims is refused
        run_study(str(study), backend="serial", out_dir=tmp_path / "s", resume=True, progress=False, report=False,
                  overrides=[("Fz_N", "4000")])


def test_a_study_sequence_with_design_in_its_base():
    from virtual_kc.study.spec import study_from_text
    text = ("name: d\nmodel: double_wishbone.yaml\nevaluate:\n  - sequence:\n      name: my_lat\n"
            "      reports: [lateral_steer]\n      base: {Fz_N: design}\n"
            "      phases: [{name: lat, sweep: {Fy_N: {from: -1000, to: 1000, steps: 5}}}]\n"
            "    responses: [lateral_steer]\n"
            "factors:\n  - {hardpoint: LAW, axis: x, values_mm: [-0.5, 0.5]}\ndesign:\n  type: full_factorial\n")
    st = study_from_text(text, "d.yaml")
    seq = st.evaluations[0].sequence
    assert not seq.design and seq.base["Fz_N"] == pytest.approx(4537.13, abs=0.01)
    assert len(seq.steps()) == 5
