"""``virtual-kc modes``: the files it writes say what :func:`virtual_kc.analysis.modes.modes` computes.

summary.json holds the same frequencies as the Python API at the same equilibrium; report.html has
the table and one picture per requested mode; modes.rrd has one timeline per mode whose frames
are one period of the mode shape (odd about the equilibrium, along the linearised shape);
``--every-step`` tracks the frequencies along a sequence (modes.csv and summary agree with modes()
at each step solved on its own); bad input is exit 2 with one line.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import re

import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.cli import main
from virtual_kc.analysis.modes import modes
from virtual_kc.analysis.modes import mode_motion
from virtual_kc.kc.runner import iter_results
from virtual_kc.kc.sequence_file import load_sequence

NO_MASS = """
name: no_mass
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left
hardpoints: {G: [10, 700, 300], CP: [10, 700, 0]}
bodies:
  block: {points: [G, CP]}
bushings:
  mount: {connects: [chassis, block], at: G, stiffness: {x: 1000, y: 2000, z: 3000, rx: 1500, ry: 3000, rz: 2000}}
wheel: {carrier: block, centre: G, contact_patch: CP}
"""

SHORT_BRAKING = """
name: short_braking
model: double_wishbone.yaml
base: {Fz_N: 4709}
load_at: contact_patch
phases:
  - name: braking
    sweep:
      Fx_N: {from: -6000, to: 2000, steps: 3}
"""


@pytest.fixture(scope="module")
def dw_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("modes") / "dw"
    assert main(["modes", "--model", "double_wishbone", "--out", str(out), "--modes", "4"]) == 0
    return out


def test_summary_holds_the_api_frequencies(dw_run):
    s = json.loads((dw_run / "summary.json").read_text())
    m = load_model("double_wishbone.yaml")
    mr = modes(solve(m, LoadCase.at_wheel(m, (0.0, 0.0, 4709.0))))
    np.testing.assert_allclose(s["modes"]["frequencies_Hz"], mr.frequencies_Hz, rtol=1e-9)
    first = s["modes"]["modes"][0]
    assert first["description"] == mr.descriptions[0] and "vertical" in first["description"]
    assert sum(v for d in first["kinetic_energy_fraction"].values() for v in d.values()) == pytest.approx(1, abs=0.01)
    assert s["equilibrium"]["inputs"] == {"Fz_N": 4709.0} and "no damping" in s["assumptions"]


def test_report_has_the_table_and_one_picture_per_mode(dw_run):
    text = (dw_run / "report.html").read_text()
    assert text.count("<img alt='mode ") == 4
    assert len(re.findall(r"<tr><td>\d+</td><td>", text)) == json.loads((dw_run / "summary.json").read_text())[
        "modes"]["n_modes"]
    assert "vertical (wheel hop)" in text


def test_rerun_file_animates_each_mode_on_its_own_timeline(dw_run):
    from rerun.chunk import RrdReader

    rows = {}
    for ch in RrdReader(str(dw_run / "modes.rrd")).stream().to_chunks():
        if ch.entity_path != "/suspension/mode/hardpoints":
            continue
        b = ch.to_record_batch()
        for tl in [n for n in b.schema.names if n.startswith("mode_")]:
            for k, v in zip(b.column(tl).to_pylist(), b.column("Points3D:positions").to_pylist()):
                if k is not None:
                    rows.setdefault(tl, {})[k] = np.array(v, float).reshape(-1, 3)
    assert sorted(rows) == [f"mode_{i}" for i in range(1, 5)]
    m = load_model("double_wishbone.yaml")
    mr = modes(solve(m, LoadCase.at_wheel(m, (0.0, 0.0, 4709.0))))
    for i in range(4):
        fr = rows[f"mode_{i + 1}"]
        n = len(fr)
        eq, up, down = fr[0], fr[n // 4], fr[3 * n // 4]
        # a quarter and three quarters of a period: equal and opposite (the linearised motion)
        d_up, d_down = up - eq, down - eq
        np.testing.assert_allclose(d_down, -d_up, atol=1e-6)
        # the motion is the mode's: the hardpoints' rate along phi_i, from the complex step through
        # the kinematics, independently of the drawing: compare with a small real step
        mo = mode_motion(mr, i)
        eps = 1e-4 * mo.amplitude
        r = dataclasses.replace(mr.result, x=mr.result.x + eps * mr.shapes[:, i], tangent=None)
        fd = (np.array(list(r.hardpoints_mm.values())) - np.array(list(mr.result.hardpoints_mm.values()))) / eps
        np.testing.assert_allclose(d_up, mo.amplitude * fd * 1e-3, atol=2e-6 + 1e-3 * np.abs(d_up).max())
        assert np.linalg.norm(d_up, axis=1).max() == pytest.approx(0.05 * _size_m(mr), rel=1e-4)  # 5 % of the size


def _size_m(mr):
    P = np.array(list(mr.result.hardpoints_mm.values()))
    return float((P.max(0) - P.min(0)).max()) * 1e-3


def test_every_step_tracks_the_frequencies_along_a_sequence(tmp_path):
    seq_file = tmp_path / "short_braking.yaml"
    seq_file.write_text(SHORT_BRAKING)
    out = tmp_path / "run"
    assert main(["modes", "--sequence", str(seq_file), "--every-step", "--out", str(out), "--no-rerun",
                 "--modes", "2"]) == 0
    s = json.loads((out / "summary.json").read_text())
    track = s["every_step"]
    assert [t["inputs"]["Fx_N"] for t in track] == [-6000.0, -2000.0, 2000.0]
    with open(out / "modes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3
    m = load_model("double_wishbone.yaml")
    for t, row in zip(track, rows):
        r = solve(m, LoadCase.at_wheel(m, (t["inputs"]["Fx_N"], 0.0, 4709.0)))
        mr = modes(r)
        np.testing.assert_allclose(t["frequencies_Hz"], mr.frequencies_Hz, rtol=1e-6)
        assert float(row["f1_Hz"]) == pytest.approx(mr.frequencies_Hz[0], rel=1e-6)
        e = m.entity_index("upright")
        f_long = mr.frequencies_Hz[int(np.argmax(mr.kinetic[:, e, 0]))]
        assert t["carrier_modes_Hz"]["longitudinal compliance"] == pytest.approx(f_long, rel=1e-9)
    assert "Along the sequence" in (out / "report.html").read_text()


def test_step_label_picks_that_equilibrium(tmp_path):
    seq_file = tmp_path / "short_braking.yaml"
    seq_file.write_text(SHORT_BRAKING)
    out = tmp_path / "run"
    label = load_sequence(str(seq_file)).steps()[2].label
    assert main(["modes", "--sequence", str(seq_file), "--step", label, "--out", str(out), "--no-rerun",
                 "--no-report"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["equilibrium"]["label"] == label and s["equilibrium"]["inputs"]["Fx_N"] == 2000.0
    res = [r for spec, r, _ in iter_results(None, load_sequence(str(seq_file))) if spec.label == label][0]
    np.testing.assert_allclose(s["modes"]["frequencies_Hz"], modes(res).frequencies_Hz, rtol=1e-12)
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


@pytest.mark.parametrize("argv, fragment", [
    (["--model", "NOMASS"], "bodies.block.inertia: found a model without masses"),
    (["--sequence", "steer", "--step", "nope"], "no step 'nope' in sequence 'steer'"),
    (["--model", "double_wishbone", "--step", "static"], "need --sequence"),
    ([], "give --model"),
])
def test_bad_input_is_exit_2_with_one_line(argv, fragment, tmp_path, capsys):
    if "NOMASS" in argv:
        p = tmp_path / "nomass.yaml"
        p.write_text(NO_MASS)
        argv = ["--model", str(p)]
    assert main(["modes", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("virtual-kc: error: ") and fragment in err[0], err
    assert not (tmp_path / "o").exists()  # nothing written



def test_run_with_modes_puts_the_frequencies_in_the_step_stream(tmp_path):
    """``virtual-kc run --modes``: every step's natural frequencies are channels of the one step
    stream, so results.csv (and every other sink) has them; they equal modes() at that state."""
    from virtual_kc.analysis.modes import MODE_CHANNELS
    from virtual_kc.kc.rows import read_csv

    seq_file = tmp_path / "short_braking.yaml"
    seq_file.write_text(SHORT_BRAKING)
    out = tmp_path / "run"
    assert main(["run", "--sequence", str(seq_file), "--modes", "--out", str(out), "--no-mcap", "--no-rerun",
                 "--no-plots", "--progress", "off"]) == 0
    rows = read_csv(out / "results.csv")
    assert len(rows) == 3 and all(k in rows[0] for k in MODE_CHANNELS)
    m = load_model("double_wishbone.yaml")
    e = m.entity_index("upright")
    for row in rows:
        mr = modes(solve(m, LoadCase.at_wheel(m, (float(row["Fx_N"]), 0.0, 4709.0))))
        assert float(row["mode_1_Hz"]) == pytest.approx(mr.frequencies_Hz[0], rel=1e-6)
        f_long = mr.frequencies_Hz[int(np.argmax(mr.kinetic[:, e, 0]))]
        assert float(row["mode_longitudinal_Hz"]) == pytest.approx(f_long, rel=1e-6)
    # without --modes the columns are what they were
    out2 = tmp_path / "plain"
    assert main(["run", "--sequence", str(seq_file), "--out", str(out2), "--no-mcap", "--no-rerun", "--no-plots",
                 "--progress", "off"]) == 0
    assert not any(k.startswith("mode_") for k in read_csv(out2 / "results.csv")[0])


def test_run_with_modes_on_a_model_without_masses_is_bad_input(tmp_path, capsys):
    p = tmp_path / "nomass.yaml"
    p.write_text(NO_MASS)
    seq = tmp_path / "s.yaml"
    seq.write_text(SHORT_BRAKING.replace("model: double_wishbone.yaml", f"model: {p}"))
    assert main(["run", "--sequence", str(seq), "--modes", "--out", str(tmp_path / "o"), "--no-mcap", "--no-rerun",
                 "--no-plots", "--progress", "off"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "found a model without masses" in err[0]
    assert not (tmp_path / "o").exists()
