"""Measured K&C data (virtual_kc.measurement), ``run --measured`` and ``virtual-kc compare``.

On a corner and an axle written here (test_spin_axis's SLA corner, its own names): a measured test
read back exactly in every format; a vendor-style export (its own names, forces in kN, zeroed at
the first sample, lateral positive outward) read through a map gives the native values; bad data
gets one line naming the file, the column and the sample; a measured test re-run along its own
input path reproduces the run that made it; compare gives exactly the difference of two runs'
summary gradients and compares loops with loops.
"""
from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from test_spin_axis import corner_text
from virtual_kc.errors import ConfigError
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.measurement import load_channel_map, load_measured, read_table
from virtual_kc.measurement.synthetic import synthetic_test, write_measured_csv
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc.report.compare import compare, load_sources, nrmse

REPO = Path(__file__).resolve().parents[1]


def vkc(*args, cwd=None):
    return subprocess.run([sys.executable, "-c", "import sys; from virtual_kc.cli import main; sys.exit(main())",
                           *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.fixture(scope="module")
def corner():
    return model_from_text(corner_text(", static_camber_deg: -1.0"), "my_sla_corner.yaml")


@pytest.fixture(scope="module")
def axle(tmp_path_factory):
    d = tmp_path_factory.mktemp("axle")
    (d / "sla.yaml").write_text(corner_text())
    (d / "my_front_axle.yaml").write_text("name: my_front\nunits: {length: mm, force: N, moment: N*mm, angle: deg}\n"
                                     "corners:\n  fl: {file: sla.yaml, suffix: _L}\n"
                                     "  fr: {file: sla.yaml, suffix: _R, mirror: true}\n")
    return load_model(d / "my_front_axle.yaml")


def test_a_native_csv_reads_back_exactly_and_reruns_along_its_path(corner, tmp_path):
    seq = load_sequence("lateral").thinned(6)
    t = synthetic_test(corner, seq, noise=0)
    p = write_measured_csv(t, tmp_path / "lat.csv")
    mt = load_measured(p)
    assert mt.driving_input == "Fy_N" and mt.n_samples == seq.n_steps
    assert set(mt.inputs) == {"Fy_N", "Fz_N"}
    for k, v in t.channels.items():
        assert np.array_equal(mt.channels[k], v), k
    # re-run along its own path: the same states as the sequence that made it
    steps = list(iter_steps(corner, mt.sequence(), compliance=False))
    assert [s.label for s in steps] == [f"sample/{k}" for k in range(1, seq.n_steps + 1)]
    for s, k in zip(steps, range(seq.n_steps)):
        for c in ("dToe_deg", "dCamber_deg", "dY_mm"):
            assert s.channels[c] == pytest.approx(t.channels[c][k], abs=1e-9)
    # loading and unloading stay distinct: the directions follow the driving input
    d = mt.directions()
    assert "up" in d and "down" in d


def test_parquet_and_mat_read_the_same_columns(corner, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    import scipy.io
    t = synthetic_test(corner, load_sequence("bounce").thinned(5), noise={"mm": 0.01, "deg": 0.002}, seed=3)
    p = write_measured_csv(t, tmp_path / "b.csv")
    cols = read_table(p)
    pq.write_table(pa.table({k: v for k, v in cols.items()}), tmp_path / "b.parquet")
    assert {k: list(v) for k, v in read_table(tmp_path / "b.parquet").items()} == {k: list(v) for k, v in cols.items()}
    # a struct of channels, as rig software writes it (field names are the columns)
    scipy.io.savemat(tmp_path / "b.mat", {"test": {k: v for k, v in cols.items()}})
    got = read_table(tmp_path / "b.mat")
    assert set(got) == set(cols)
    for k in cols:
        assert np.array_equal(got[k], cols[k]), k
    # one variable per channel works too
    scipy.io.savemat(tmp_path / "c.mat", {k: v for k, v in cols.items()})
    assert set(read_table(tmp_path / "c.mat")) == set(cols)
    assert load_measured(tmp_path / "b.mat").driving_input == "wheel_travel_mm"


SPMM_MAP = """
name: my_rig_export
drives: Fy_N
time: {name: Times}
wheels:
  fl:
    side: left
    columns:
      Fy_N: {name: FLWheelForceYkN, scale: 1000, outward: true}
      Fz_N: {name: FLWheelForceZkN, scale: 1000}
      dToe_deg: {name: FLToeInDeg, zero: first}
      dCamber_deg: {name: FLCamberDeg, zero: first}
      dY_mm: {name: FLCentreYOutwardMm, outward: true, zero: first}
  fr:
    side: right
    columns:
      Fy_N: {name: FRWheelForceYkN, scale: 1000, outward: true}
      Fz_N: {name: FRWheelForceZkN, scale: 1000}
      dToe_deg: {name: FRToeInDeg, zero: first}
      dCamber_deg: {name: FRCamberDeg, zero: first}
      dY_mm: {name: FRCentreYOutwardMm, outward: true, zero: first}
"""


def _vendor_copy(t, path):
    """A vendor-style export of an axle test: kN, zeroed at the first sample, Y outward."""
    cols = {"Times": t.time_s * 0.1}
    for w, s, V in (("fl", 1.0, "FL"), ("fr", -1.0, "FR")):
        cols[f"{V}WheelForceYkN"] = s * t.inputs["left.Fy_N" if w == "fl" else "right.Fy_N"] / 1000.0 \
            if "left.Fy_N" in t.inputs else s * t.inputs["Fy_N"] / 1000.0
        cols[f"{V}WheelForceZkN"] = t.inputs["Fz_N"] / 1000.0
        for c, name in (("dToe_deg", "ToeInDeg"), ("dCamber_deg", "CamberDeg")):
            y = t.channels[f"{w}.{c}"]
            cols[f"{V}{name}"] = y - y[0]
        y = s * t.channels[f"{w}.dY_mm"]
        cols[f"{V}CentreYOutwardMm"] = y - y[0]
    with open(path, "w", newline="") as f:
        wr = csv.writer(f, lineterminator="\n")
        wr.writerow(list(cols))
        for k in range(t.n_samples):
            wr.writerow([repr(float(v[k])) for v in cols.values()])


def test_a_vendor_export_through_its_map_gives_the_native_values(axle, tmp_path):
    t = synthetic_test(axle, load_sequence("lateral_parallel").thinned(6), noise=0)
    _vendor_copy(t, tmp_path / "export.csv")
    (tmp_path / "map.yaml").write_text(SPMM_MAP)
    mt = load_measured(tmp_path / "export.csv", tmp_path / "map.yaml")
    assert [(w.name, w.side) for w in mt.wheels] == [("fl", "left"), ("fr", "right")]
    assert mt.driving_input == "fl.Fy_N"
    for w in ("fl", "fr"):
        for c in ("dToe_deg", "dCamber_deg", "dY_mm"):
            y = t.channels[f"{w}.{c}"]
            assert np.allclose(mt.channels[f"{w}.{c}"], y - y[0], atol=1e-12), (w, c)
            assert mt.zero[f"{w}.{c}"] == 0
    # the right wheel's lateral force: outward positive in the file, -Y in virtual_kc's frame
    Fy = t.inputs.get("Fy_N")
    assert np.allclose(mt.inputs["fr.Fy_N"], Fy, atol=1e-9) and np.allclose(mt.inputs["fl.Fy_N"], Fy, atol=1e-9)
    assert np.allclose(mt.channels["fr.dTrack_mm"], -mt.channels["fr.dY_mm"])


def test_the_bundled_spmm_map_reads_its_example_export():
    ex = REPO / "examples" / "correlation"
    cmap = load_channel_map(ex / "spmm_map.yaml")
    names = {c.source for c in cmap.columns}
    for n in ("FrontLHwheelForceYN", "FrontLHwheeltoeindeg", "FrontLHwheelcamberdeg", "FrontLHwheelcentreXdispmm"):
        assert n in names
    mt = load_measured(ex / "measured" / "lateral_spmm.csv", ex / "spmm_map.yaml")
    native = load_measured(ex / "measured" / "lateral.csv")
    assert mt.n_samples == native.n_samples
    y = native.channels["dToe_deg"]
    assert np.allclose(mt.channels["dToe_deg"], y - y[0], atol=1e-9)
    y = native.channels["dY_mm"]
    assert np.allclose(mt.channels["dY_mm"], y - y[0], atol=1e-9)


BAD = [
    ("no_unit", "time_s,Fy_N,Fz_N,dToe\n0,0,4709,0\n1,100,4709,0.1\n", None, "dToe", "no unit"),
    ("nan", "time_s,Fy_N,Fz_N,dToe_deg\n0,0,4709,0\n1,100,4709,\n2,200,4709,0.3\n", None, "dToe_deg", "sample 2"),
    ("inf", "time_s,Fy_N,Fz_N,dToe_deg\n0,0,4709,0\n1,100,4709,inf\n", None, "dToe_deg", "infinite value at sample 2"),
    ("backwards", "time_s,Fy_N,Fz_N,dToe_deg\n0,0,4709,0\n2,100,4709,0.1\n1,200,4709,0.2\n", None, "time_s",
     "time going backwards at sample 3"),
    ("text", "time_s,Fy_N,dToe_deg\n0,0,0\n1,ten,0.1\n", None, "Fy_N", "'ten' at sample 2"),
    ("zero_drive", "Times,FLy,FLtoe\n0,0,0.1\n1,0,0.2\n", "drives: Fy_N\nwheel:\n  columns:\n    Fy_N: FLy\n"
     "    dToe_deg: FLtoe\n", "FLy (Fy_N)", "zero in every sample"),
    ("missing", "Times,FLy\n0,0\n1,100\n", "wheel:\n  columns:\n    Fy_N: FLy\n    dToe_deg: FLtoe\n", "FLtoe",
     "no column 'FLtoe'"),
]


@pytest.mark.parametrize("name, text, cmap, column, says", BAD, ids=[b[0] for b in BAD])
def test_bad_measured_data_gets_one_line_naming_file_column_and_sample(tmp_path, name, text, cmap, column, says):
    p = tmp_path / f"{name}.csv"
    p.write_text(text)
    mp = None
    if cmap:
        mp = tmp_path / "m.yaml"
        mp.write_text(cmap)
    with pytest.raises(ConfigError) as e:
        load_measured(p, mp)
    msg = str(e.value)
    assert "\n" not in msg and f"{name}.csv" in msg and column in msg and says in msg, msg
    # the command says the same, exit 2, and writes no run folder
    r = vkc("run", "--measured", p, *(["--map", mp] if mp else []), "--model", "double_wishbone",
            "--out", tmp_path / "run", "--no-rerun", "--no-plots")
    assert r.returncode == 2 and says in r.stderr, r.stderr
    assert not (tmp_path / "run" / "results.csv").exists()


def test_bad_maps_name_the_field(tmp_path):
    for text, says in (("wheel: {columns: {dToe_deg: {name: a, zero: sometimes}}}", "none, first"),
                       ("wheel: {columns: {dToe_deg: {name: a, outward: true}}}", "outward only on a lateral"),
                       ("wheel: {columns: {dToe_deg: {name: a, sign: 2}}}", "+1 or -1"),
                       ("wheels: {fl: {columns: {dToe_deg: a}}}", "side"),
                       ("wheel: {columns: {Fy_N: a}}\nwheels: {}", "wheel (a single corner) or wheels")):
        (tmp_path / "m.yaml").write_text(text)
        with pytest.raises(ConfigError) as e:
            load_channel_map(tmp_path / "m.yaml")
        assert "m.yaml" in str(e.value) and says in str(e.value), str(e.value)


def test_run_measured_and_compare_give_exactly_the_runs_difference(corner, tmp_path):
    """``virtual-kc run --measured`` on two models; ``compare`` of the two run folders gives
    exactly the difference of their summary.json gradients, and the channels' nRMSE."""
    (tmp_path / "mine.yaml").write_text(corner.source_text)
    stiffer = corner.source_text.replace("soft: {x: 1500, y: 2500", "soft: {x: 1500, y: 3000")
    assert stiffer != corner.source_text
    (tmp_path / "stiffer.yaml").write_text(stiffer)
    t = synthetic_test(corner, load_sequence("lateral").thinned(8), noise={"mm": 0.01, "deg": 0.002}, seed=1)
    write_measured_csv(t, tmp_path / "lat.csv")
    for name in ("mine", "stiffer"):
        r = vkc("run", "--measured", tmp_path / "lat.csv", "--model", tmp_path / f"{name}.yaml", "--out",
                tmp_path / name, "--no-rerun", "--no-plots")
        assert r.returncode == 0, r.stderr
        assert "driven by Fy_N" in r.stdout
    r = vkc("compare", tmp_path / "mine", tmp_path / "stiffer", tmp_path / "lat.csv", "--out", tmp_path / "cmp")
    assert r.returncode == 0, r.stderr
    a = json.loads((tmp_path / "mine" / "summary.json").read_text())["gradients"]
    b = json.loads((tmp_path / "stiffer" / "summary.json").read_text())["gradients"]
    rows = list(csv.DictReader(open(tmp_path / "cmp" / "gradients.csv")))
    assert {r["gradient"] for r in rows} == set(a)
    for row in rows:
        k = row["gradient"]
        assert float(row["mine"]) == a[k]["value"] and float(row["stiffer"]) == b[k]["value"]
        assert float(row["stiffer - mine"]) == b[k]["value"] - a[k]["value"]
        assert float(row["stiffer vs mine %"]) == pytest.approx(100 * (b[k]["value"] - a[k]["value"]) / abs(a[k]["value"]))
    lat = [r for r in rows if r["gradient"] == "lateral_steer_deg_per_kN"][0]
    assert abs(float(lat["lat.csv"]) - float(lat["mine"])) < 0.05 * abs(float(lat["mine"]))  # noisy, same model
    ch = {r["channel"]: r for r in csv.DictReader(open(tmp_path / "cmp" / "channels.csv"))}
    # the measurement (noise 0.002 deg on a toe range of about 1 deg) against the model that made it
    assert float(ch["dToe_deg"]["lat.csv"]) < 0.01
    assert float(ch["dToe_deg"]["stiffer"]) > float(ch["dToe_deg"]["lat.csv"])
    assert (tmp_path / "cmp" / "report.html").is_file() and (tmp_path / "cmp" / "plots" / "dToe_deg.png").is_file()


def test_a_loop_is_compared_branch_by_branch_on_another_path():
    x = np.concatenate([np.linspace(-1, 1, 21), np.linspace(1, -1, 21)[1:]])
    y = np.where(np.arange(len(x)) < 21, x + 0.1, x - 0.1)  # a loop: loading above, unloading below
    xs = np.concatenate([np.linspace(-1, 1, 8), np.linspace(1, -1, 8)[1:]])  # the same loop, coarser
    ys = np.where(np.arange(len(xs)) < 8, xs + 0.1, xs - 0.1)
    d = lambda v: ["up" if i and v[i] > v[i - 1] else "down" if i else "up" for i in range(len(v))]  # noqa: E731
    assert nrmse(x, y, d(x), xs, ys, d(xs)) == pytest.approx(0.0, abs=1e-12)
    # compared as one curve (no branches) the loop's width would show as an error
    assert nrmse(x, y, d(x), xs, ys + 0.2 * (np.arange(len(xs)) >= 8), d(xs)) == pytest.approx(0.2 / np.ptp(y) *
                                                                                             math.sqrt(20 / 40), rel=0.1)


def test_compare_of_an_axle_per_wheel(axle, tmp_path):
    t = synthetic_test(axle, load_sequence("lateral_parallel").thinned(6), noise={"mm": 0.01, "deg": 0.002}, seed=2)
    write_measured_csv(t, tmp_path / "axle.csv")
    r = vkc("run", "--measured", tmp_path / "axle.csv", "--model", axle.file, "--out", tmp_path / "run",
            "--no-rerun", "--no-plots")
    assert r.returncode == 0, r.stderr
    cmp = compare(load_sources([str(tmp_path / "axle.csv"), str(tmp_path / "run")]))
    wheels = {row["wheel"] for row in cmp.gradient_rows}
    assert wheels == {"fl", "fr"}
    ls = {(row["wheel"], row["gradient"]): row for row in cmp.gradient_rows}
    a, b = ls[("fl", "lateral_steer_deg_per_kN")], ls[("fr", "lateral_steer_deg_per_kN")]
    assert a["run"] == pytest.approx(b["run"], rel=1e-6)  # a mirrored axle: the same per wheel
    assert {(r["wheel"], r["channel"]) for r in cmp.channel_rows} >= {("fl", "dToe_deg"), ("fr", "dToe_deg")}
