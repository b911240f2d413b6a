"""Design studies on axles, exactly as on corners (issue 26, item 1): per-wheel and axle
responses, every factor kind on a corner's suffixed elements, the anti-roll bar rate factor, and
the nominal variant equal to a plain ``virtual-kc run`` (serial and on a local Dask cluster).

Run on the bundled ``double_wishbone_axle.yaml`` and on an axle written here, with its own corner
file, hardpoints, names and bar, in a file not named "axle" (``front_of_my_car.yaml``). The roll
and bounce sequences are written here too, as copies of the bundled ones without their
``applies_to`` (which, until sequences apply by structure, names axle files by pattern)."""
from __future__ import annotations

import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from virtual_kc.errors import ConfigError
from virtual_kc.model.loading import load_model
from virtual_kc.study.engine import read_dataset, run_study
from virtual_kc.study.evaluate import VariantBuilder
from virtual_kc.study.spec import load_study

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

# A double wishbone of our own: names, coordinates, rates and preload that are not the paper's.
MY_CORNER = """\
name: my_wishbone
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left
hardpoints:
  ua_front: [60, 420, 500]
  ua_rear:  [-200, 440, 490]
  ua_ball:  [-20, 690, 470]
  la_front: [10, 320, 220]
  la_rear:  [-320, 360, 230]
  la_ball:  [20, 730, 205]
  tie_in:   [130, 410, 470]
  tie_out:  [110, 690, 460]
  coil_top: [20, 420, 720]
  coil_bot: [0, 620, 190]
  hub:      [0, 780, 330]
  patch:    [0, 780, 0]
bushing_types:
  frame_mount: {x: 1200, y: 2500, z: 2500, rx: 2000, ry: 25000, rz: 25000}
  knuckle_joint: {x: 5000, y: 5000, z: 5000, rx: 100, ry: 1000, rz: 1000}
bodies:
  top_arm: {points: [ua_front, ua_rear, ua_ball], reference: ua_front}
  bottom_arm: {points: [la_front, la_rear, la_ball, coil_bot], reference: la_front}
  knuckle: {points: [ua_ball, la_ball, tie_out, hub, patch], reference: ua_ball}
spring_rods:
  coil:
    role: spring
    ends: [coil_top, coil_bot]
    axial: {type: linear, rate: 45}
    preload: {force_N: 6000}
    bump_stop: {clearance_mm: 40, curve: {type: polynomial, coefficients: [50, 5]}}
  tie:
    role: trackrod
    ends: [tie_in, tie_out]
    axial: {type: linear, rate: 4000}
bushings:
  ua_front: {connects: [chassis, top_arm], at: ua_front, stiffness: frame_mount}
  ua_rear:  {connects: [chassis, top_arm], at: ua_rear, stiffness: frame_mount}
  ua_ball:  {connects: [top_arm, knuckle], at: ua_ball, stiffness: knuckle_joint}
  la_front: {connects: [chassis, bottom_arm], at: la_front, stiffness: frame_mount}
  la_rear:  {connects: [chassis, bottom_arm], at: la_rear, stiffness: frame_mount}
  la_ball:  {connects: [bottom_arm, knuckle], at: la_ball, stiffness: knuckle_joint}
  tie_in:   {connects: [rack, tie], at: tie_in, stiffness: frame_mount}
  tie_out:  {connects: [tie, knuckle], at: tie_out, stiffness: knuckle_joint}
  coil_top: {connects: [chassis, coil], at: coil_top, stiffness: frame_mount}
  coil_bot: {connects: [bottom_arm, coil], at: coil_bot, stiffness: knuckle_joint}
rack: {axis: [0, 1, 0]}
wheel: {carrier: knuckle, centre: hub, contact_patch: patch, radius_mm: 330, width_mm: 215}
"""

MY_AXLE = """\
name: my_front
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  lf: {file: my_wishbone.yaml, suffix: _lh}
  rf: {file: my_wishbone.yaml, mirror: true, suffix: _rh}
hardpoints:
  stab_bearing_lh: [-260, 340, 270]
  stab_bearing_rh: [-260, -340, 270]
  stab_arm_lh: [-60, 540, 330]
  stab_arm_rh: [-60, -540, 330]
  stab_drop_lh: [-60, 540, 215]
  stab_drop_rh: [-60, -540, 215]
anti_roll_bars:
  stab:
    pivots: [stab_bearing_lh, stab_bearing_rh]
    arm_ends: [stab_arm_lh, stab_arm_rh]
    drop_links:
      - {to: stab_drop_lh, body: bottom_arm_lh}
      - {to: stab_drop_rh, body: bottom_arm_rh}
    rate_Nm_per_deg: 15
"""


def _without_applies_to(name: str) -> str:
    data = yaml.safe_load((REPO / "test_sequences" / f"{name}.yaml").read_text())
    data.pop("applies_to", None)
    data.pop("model", None)
    return yaml.safe_dump(data, sort_keys=False)


@pytest.fixture
def my_car(tmp_path):
    """The folder of our own axle: front_of_my_car.yaml, its corner file and our copies of the
    roll and parallel bounce sequences."""
    (tmp_path / "my_wishbone.yaml").write_text(MY_CORNER)
    (tmp_path / "front_of_my_car.yaml").write_text(MY_AXLE)
    (tmp_path / "my_roll.yaml").write_text(_without_applies_to("roll"))
    (tmp_path / "my_bounce.yaml").write_text(_without_applies_to("bounce_parallel"))
    return tmp_path


def _study(folder: Path, model: str, roll: str, bounce: str, wheel: str, bar: str, factors: str,
           name="my_axle_study", design="full_factorial") -> Path:
    text = textwrap.dedent(f"""\
        name: {name}
        model: {model}
        evaluate:
          - sequence: {roll}
            responses: [roll_stiffness, {bar}.bar_roll_stiffness, {wheel}.roll_steer, roll_camber]
          - sequence: {bounce}
            responses: [{wheel}.bump_steer, wheel_rate, {{channel: {wheel}.pad_force_N, step: bounce/up/012}}]
        factors:
        """) + textwrap.indent(textwrap.dedent(factors).strip(), "  ") + f"\ndesign:\n  type: {design}\n"
    p = folder / f"{name}.yaml"
    p.write_text(text)
    return p


def _plain_run(seq, model) -> dict:
    from virtual_kc.apps.run import run_sequence
    with tempfile.TemporaryDirectory() as d:
        out = run_sequence(seq, model=model, out_dir=Path(d) / "run", mcap=False, rerun=None, plots=False,
                           progress=False)
    assert out.exit_code == 0
    return {k: g["value"] for k, g in out.summary["gradients"].items()}


def _check_nominal(study_file: Path, out_dir: Path, data: dict, nominal_index: int, runs: list, model,
                   heads_chunk: bool):
    """Every gradient response of the nominal variant equals the plain runs' (``runs``: the
    sequence of each evaluation): the summary's nominal (solved from the design state, as a plain
    run) to 1e-9; the dataset's row ``nominal_index`` to 1e-9 too when it heads its chunk (solved as
    a plain run solves it), else to the solver's tolerance (warm-started from the previous
    variant of its chunk: the same equilibrium, converged from elsewhere)."""
    import json
    st = load_study(study_file)
    nominal = json.loads((out_dir / "summary.json").read_text())["nominal"]
    assert nominal["converged"]
    checked = 0
    for ev, seq in zip(st.evaluations, runs):
        ref = _plain_run(seq, model)
        for r in ev.responses:
            if r.gradient:
                scale = max(1.0, abs(ref[r.gradient]))
                assert abs(nominal["responses"][r.name] - ref[r.gradient]) <= 1e-9 * scale, \
                    (r.name, nominal["responses"][r.name], ref[r.gradient])
                tol = 1e-9 if heads_chunk else 1e-6
                assert abs(data[r.name][nominal_index] - ref[r.gradient]) <= tol * scale, \
                    (r.name, data[r.name][nominal_index], ref[r.gradient])
                checked += 1
    return checked


def test_bundled_axle_study_converges_and_its_nominal_is_the_plain_run(tmp_path):
    # the reproduction: a hardpoint of the left corner by its suffixed name, roll and
    # parallel bounce; before the fix 0/3 variants converged (the gradients were resolved as a
    # single corner's: the lockstep pad inputs held at their base values, the regressor unprefixed)
    p = _study(tmp_path, "double_wishbone_axle.yaml", "roll", "bounce_parallel", "front_left", "front_bar",
               "- {hardpoint: TRw_L, axis: z, values_mm: [-1, 0, 1]}")
    out = run_study(p, backend="serial", out_dir=tmp_path / "out", progress=False, report=False)
    assert out.n_converged == out.n_variants == 3
    data = read_dataset(out.out_dir)
    st = load_study(p)
    names = [r.name for r in st.responses]
    # per-wheel keys as virtual-kc run names them; a bare wheel gradient on an axle gives every wheel's
    assert names == ["roll_stiffness_Nm_per_deg", "front_bar.bar_roll_stiffness_Nm_per_deg",
                     "front_left.roll_steer_deg_per_deg", "front_left.roll_camber_deg_per_deg",
                     "front_right.roll_camber_deg_per_deg", "front_left.bump_steer_deg_per_m",
                     "front_left.wheel_rate_N_per_mm", "front_right.wheel_rate_N_per_mm",
                     "front_left.pad_force_N@bounce/up/012"]
    assert _check_nominal(p, out.out_dir, data, 1, ["roll", "bounce_parallel"], "double_wishbone_axle.yaml",
                          heads_chunk=False) == 8
    # the values docs/axles.md gives for this axle
    assert abs(data["roll_stiffness_Nm_per_deg"][1] - 982.7) < 0.1
    assert abs(data["front_left.roll_steer_deg_per_deg"][1] + 0.321) < 0.001
    # the left trackrod's outer point moves the left wheel's bump steer (a tie-rod height error
    # is what bump steer is made of), and only a little the right one's
    bs = data["front_left.bump_steer_deg_per_m"]
    assert abs(bs[2] - bs[0]) > 1.0 and np.sign(bs[2] - bs[1]) == np.sign(bs[1] - bs[0])
    # the mirror image: the left camber in roll is minus the right one at the nominal
    assert abs(data["front_left.roll_camber_deg_per_deg"][1] + data["front_right.roll_camber_deg_per_deg"][1]) < 1e-9


def test_bundled_axle_spring_and_bar_factors_follow_the_physics(tmp_path):
    p = _study(tmp_path, "double_wishbone_axle.yaml", "roll", "bounce_parallel", "front_left", "front_bar",
               """\
               - {spring_rate: spring_L, values: [0.5, 1.0]}
               - {anti_roll_bar_rate: front_bar, values: [1.0, 2.0]}
               - {bushing_rate: LAFc_R, values: [1.0]}
               """.replace("values: [1.0]}", "values: [1.0, 1.0001]}"))
    out = run_study(p, backend="serial", out_dir=tmp_path / "out", progress=False, report=False)
    assert out.n_converged == out.n_variants == 8
    d = read_dataset(out.out_dir)
    spring, bar = d["spring_L.rate_scale"], d["front_bar.rate_scale"]
    lafc = d["LAFc_R.rate_scale"]
    sel = lambda s, b: np.flatnonzero((spring == s) & (bar == b) & (lafc == 1.0))[0]  # noqa: E731
    # halving the left spring lowers the left wheel rate only (parallel bounce: the bar does not twist)
    wl, wr = d["front_left.wheel_rate_N_per_mm"], d["front_right.wheel_rate_N_per_mm"]
    assert wl[sel(0.5, 1.0)] < 0.8 * wl[sel(1.0, 1.0)]
    assert abs(wr[sel(0.5, 1.0)] - wr[sel(1.0, 1.0)]) < 0.01 * wr[sel(1.0, 1.0)]
    # doubling the bar's rate nearly doubles its share of the roll stiffness (its pivots and the
    # bushings in series keep it below 2x) and adds that much to the axle's
    k1, k2 = (d["front_bar.bar_roll_stiffness_Nm_per_deg"][sel(1.0, b)] for b in (1.0, 2.0))
    assert 1.8 < k2 / k1 < 2.0
    r1, r2 = (d["roll_stiffness_Nm_per_deg"][sel(1.0, b)] for b in (1.0, 2.0))
    assert abs((r2 - r1) - (k2 - k1)) < 0.1 * (k2 - k1)
    # the nominal row is the plain run
    nominal = sel(1.0, 1.0)
    assert _check_nominal(p, out.out_dir, d, nominal, ["roll", "bounce_parallel"], "double_wishbone_axle.yaml",
                          heads_chunk=nominal == 0) == 8


def test_bar_rate_factor_scales_the_bar_twist_curve_only():
    st_text = textwrap.dedent("""\
        name: bar_only
        model: macpherson_axle.yaml
        evaluate:
          - sequence: roll
            responses: [roll_stiffness]
        factors:
          - {anti_roll_bar_rate: front_bar, scale: [0.5, 1.5]}
        design: {type: full_factorial, levels: 3}
        """)
    from virtual_kc.study.spec import study_from_text
    st = study_from_text(st_text, str(REPO / "studies" / "x.yaml"))
    m = st.model
    v = VariantBuilder(st).build([1.5])
    bar = m.anti_roll_bars[0]
    for b0, b1 in zip(m.bushings, v.bushings):
        for k, (c0, c1) in enumerate(zip(b0.curves, b1.curves)):
            if b0.name == bar.torsion_bushing and k == bar.twist_direction:
                assert abs(c1(2.0) - 1.5 * c0(2.0)) < 1e-9 * abs(c0(2.0)) and c0(2.0) != 0
            else:
                assert c0 is c1


def test_own_axle_not_named_axle_studies_like_a_bundled_one(my_car):
    """front_of_my_car.yaml: our corner, our names, our bar; every factor kind on suffixed
    elements; the nominal variant equals the plain runs."""
    p = _study(my_car, "front_of_my_car.yaml", "my_roll.yaml", "my_bounce.yaml", "lf", "stab", """\
        - {hardpoint: tie_out_lh, axis: z, values_mm: [0, 1]}
        - {spring_rate: coil_rh, values: [1.0, 0.8]}
        - {trackrod_rate: tie_lh, values: [1.0, 0.5]}
        - {spring_preload: coil_lh, values_N: [0, 200]}
        - {bushing_rate: la_front_lh, values: [1.0, 1.2]}
        - {anti_roll_bar_rate: stab, values: [1.0, 1.5]}
        """, name="own_axle", design="one_at_a_time")
    st = load_study(p)
    assert [f.name for f in st.factors] == ["tie_out_lh.z_mm", "coil_rh.rate_scale", "tie_lh.rate_scale",
                                            "coil_lh.preload_offset_N", "la_front_lh.rate_scale", "stab.rate_scale"]
    # the spring's stops stay out of the rate factor: the corner's own curve and bump stop
    base, stops = st.rod_parts["coil_rh"]
    assert base(10.0) == pytest.approx(450.0) and len(stops) == 1
    out = run_study(p, backend="serial", out_dir=my_car / "out", progress=False, report=False)
    assert out.n_converged == out.n_variants == 7
    d = read_dataset(out.out_dir)
    model = load_model(my_car / "front_of_my_car.yaml")
    assert _check_nominal(p, out.out_dir, d, 0, [str(my_car / "my_roll.yaml"), str(my_car / "my_bounce.yaml")],
                          model, heads_chunk=True) == 8

    def alone(i):  # one at a time: the nominal first, then each factor at its other value alone
        return i + 1

    wl, wr = d["lf.wheel_rate_N_per_mm"], d["rf.wheel_rate_N_per_mm"]
    # a softer right coil: the right wheel rate drops by about the coil's share, the left stays
    assert wr[alone(1)] < wr[0] - 2.0 and abs(wl[alone(1)] - wl[0]) < 0.01 * wl[0]
    # a stiffer bar: more roll stiffness, parallel bounce untouched
    assert d["roll_stiffness_Nm_per_deg"][alone(5)] > d["roll_stiffness_Nm_per_deg"][0] + 50
    assert abs(wl[alone(5)] - wl[0]) < 1e-6 * wl[0]
    # the left tie rod's outer point 1 mm up changes the left bump steer
    assert abs(d["lf.bump_steer_deg_per_m"][alone(0)] - d["lf.bump_steer_deg_per_m"][0]) > 0.5
    # more preload on the left coil: more pad force at the design position (displacement control)
    pf = d["lf.pad_force_N@bounce/up/012"]
    assert pf[alone(3)] > pf[0] + 50


@pytest.mark.slow
@pytest.mark.parametrize("which", ["own", "bundled"])
def test_axle_study_on_a_local_dask_cluster_equals_serial_and_its_nominal_the_plain_run(my_car, which):
    if which == "own":
        args = ("front_of_my_car.yaml", "my_roll.yaml", "my_bounce.yaml", "lf", "stab")
        factors = "- {anti_roll_bar_rate: stab, values: [0.5, 1.0]}\n- {spring_rate: coil_lh, values: [1.0, 1.2]}"
        bar, spring = "stab.rate_scale", "coil_lh.rate_scale"
        runs = [str(my_car / "my_roll.yaml"), str(my_car / "my_bounce.yaml")]
        model = load_model(my_car / "front_of_my_car.yaml")
    else:
        args = ("double_wishbone_axle.yaml", "roll", "bounce_parallel", "front_left", "front_bar")
        factors = "- {anti_roll_bar_rate: front_bar, values: [0.5, 1.0]}\n- {spring_rate: spring_R, values: [1.0, 1.2]}"
        bar, spring = "front_bar.rate_scale", "spring_R.rate_scale"
        runs = ["roll", "bounce_parallel"]
        model = "double_wishbone_axle.yaml"
    p = _study(my_car, *args, factors, name=f"{which}_axle_dask")
    proc = subprocess.run([str(BIN / "virtual-kc"), "study", str(p), "--out", str(my_car / "local"), "--no-plots",
                           "--workers", "2"], capture_output=True, text=True, timeout=600, cwd=str(my_car))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "local cluster of 2 worker processes" in proc.stdout
    dask_data = read_dataset(my_car / "local")
    serial = read_dataset(run_study(p, backend="serial", out_dir=my_car / "serial", progress=False,
                                    report=False).out_dir)
    assert sorted(dask_data) == sorted(serial)
    for k in serial:
        if serial[k].dtype.kind == "f":
            assert np.array_equal(serial[k].view(np.int64), dask_data[k].view(np.int64)), k
    nominal = int(np.flatnonzero((dask_data[bar] == 1.0) & (dask_data[spring] == 1.0))[0])
    assert _check_nominal(p, my_car / "local", dask_data, nominal, runs, model, heads_chunk=nominal == 0) == 8
    assert _check_nominal(p, my_car / "serial", serial, nominal, runs, model, heads_chunk=nominal == 0) == 8


def test_axle_study_carries_the_corner_files(my_car):
    """A worker elsewhere has none of the files: the study's source carries the corner file."""
    p = _study(my_car, "front_of_my_car.yaml", "my_roll.yaml", "my_bounce.yaml", "lf", "stab",
               "- {anti_roll_bar_rate: stab, values: [0.5, 1.0]}", name="carried")
    st = load_study(p)
    kinds = [(k, n) for k, n, _, _ in st.source.sources]
    assert ("corner", "my_wishbone.yaml") in kinds
    from virtual_kc.study.spec import study_from_source
    import os
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as d:
        (my_car / "my_wishbone.yaml").rename(Path(d) / "gone.yaml")  # the corner file is no longer on disk
        try:
            os.chdir(d)
            again = study_from_source(st.source)
        finally:
            os.chdir(cwd)
            (Path(d) / "gone.yaml").rename(my_car / "my_wishbone.yaml")
    assert again.source.digest == st.source.digest
    assert [b.name for b in again.model.bushings] == [b.name for b in st.model.bushings]
    assert all(np.array_equal(again.model.hardpoints[k], v) for k, v in st.model.hardpoints.items())


@pytest.mark.parametrize("response, found", [
    ("front_left.roll_stear", "did you mean 'front_left.roll_steer'"),
    ("rear_left.roll_steer", "does not report on the model"),
])
def test_axle_response_errors_name_the_keys(tmp_path, response, found):
    p = tmp_path / "s.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: bad
        model: double_wishbone_axle.yaml
        evaluate:
          - sequence: roll
            responses: [{response}]
        factors:
          - {{hardpoint: TRw_L, axis: z, values_mm: [-1, 1]}}
        design: {{type: full_factorial}}
        """))
    with pytest.raises(ConfigError) as e:
        load_study(p)
    assert e.value.field == "evaluate[0].responses[0]" and found in str(e.value), str(e.value)
    assert "front_left.roll_steer_deg_per_deg" in str(e.value)


@pytest.mark.parametrize("factor, field, found", [
    ("{spring_rate: sprng_L, scale: [0.8, 1.2]}", "factors[0].spring_rate", "did you mean 'spring_L'"),
    ("{anti_roll_bar_rate: front_baar, scale: [0.8, 1.2]}", "factors[0].anti_roll_bar_rate",
     "did you mean 'front_bar'"),
    ("{hardpoint: TRw_l, axis: z, values_mm: [-1, 1]}", "factors[0].hardpoint", "did you mean 'TRw_L'"),
    ("{anti_roll_bar_rate: front_bar, scale: [0, 1.2]}", "factors[0].scale", "a lowest value of 0"),
])
def test_axle_factor_errors(tmp_path, factor, field, found):
    p = tmp_path / "s.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: bad
        model: double_wishbone_axle.yaml
        evaluate:
          - sequence: roll
            responses: [roll_stiffness]
        factors:
          - {factor}
        design: {{type: full_factorial}}
        """))
    with pytest.raises(ConfigError) as e:
        load_study(p)
    assert e.value.field == field and found in str(e.value), str(e.value)


def test_a_sequence_rod_rate_parameter_on_an_axle_corner_rod(my_car):
    """A sequence's rod_rate_scale on a corner's suffixed rod (was a KeyError: the axle file has
    no spring_rods of its own): the rod's curve without its stops is scaled, the stops, the
    preload and the other corner stay."""
    import re
    from virtual_kc.kc.runner import ModelVariants
    from virtual_kc.kc.sequence_file import sequence_from_text
    text = (REPO / "test_sequences" / "sensitivity.yaml").read_text().replace(
        "rod_rate_scale: {rod: spring}", "rod_rate_scale: {rod: coil_lh}")
    text = re.sub(r"(?m)^(model|applies_to):.*$", "", text)
    seq = sequence_from_text(text, str(my_car / "sens.yaml"))
    m = load_model(my_car / "front_of_my_car.yaml")
    seq.check_model(m)
    name = next(p.name for p in seq.parameters.values() if p.kind == "rod_rate_scale")
    inputs = {p.name: 1.0 for p in seq.parameters.values()}
    v = ModelVariants(m, seq).get({**inputs, name: 2.0})
    lh, rh = v.spring_rod("coil_lh"), v.spring_rod("coil_rh")
    assert lh.axial(10.0) == pytest.approx(2 * m.spring_rod("coil_lh").axial(10.0))  # 90 N/mm below the stop
    # beyond the bump stop's 40 mm clearance the stop adds what it did (not doubled)
    stop = m.spring_rod("coil_lh").axial(45.0) - 45 * 45.0
    assert lh.axial(45.0) == pytest.approx(45 * 90.0 + stop)
    assert rh.axial is m.spring_rod("coil_rh").axial and lh.preload_N == m.spring_rod("coil_lh").preload_N
