"""Design studies (virtual_kc/study/, ``virtual-kc study``): the file format, variants, designs,
the engines (serial, local Dask cluster, an existing cluster, a worker killed), the dataset and
the analysis. The cluster tests run real ``dask scheduler`` / ``dask worker`` processes."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from virtual_kc.cli import main
from virtual_kc.errors import ConfigError
from virtual_kc.kc.gradients import fit_all, resolve
from virtual_kc.kc.rows import row_of
from virtual_kc.kc.runner import ModelVariants, iter_steps
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_data
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc import LoadCase, solve
from virtual_kc.study.analysis import sobol_indices, src
from virtual_kc.study.engine import StudyOutputError, chunk_path, read_dataset, run_study
from virtual_kc.study.evaluate import VariantBuilder, evaluate_chunk
from virtual_kc.study.spec import design_matrix, load_study, n_variants

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

FORCES = """
      name: small_forces
      reports: [lateral_steer, lateral_camber, brake_steer]
      base: {Fz_N: 4709}
      phases:
        - name: forces
          steps:
            - {label: static}
            - {label: lateral_in, Fy_N: -1000}
            - {label: lateral_out, Fy_N: 1000}
            - {label: braking, Fx_N: -1000}
            - {label: traction, Fx_N: 1000}
"""


def small_study(factors: str, design: str, chunk: int | None = 10, extra_responses: str = "") -> str:
    return (f"name: small\nmodel: double_wishbone.yaml\nevaluate:\n  - sequence:{FORCES}"
            f"    responses: [lateral_steer, lateral_camber, brake_steer{extra_responses}]\n"
            f"factors:\n{textwrap.indent(factors.strip(), '  ')}\ndesign:\n{textwrap.indent(design.strip(), '  ')}\n"
            + (f"chunk_size: {chunk}\n" if chunk else ""))


def write(tmp_path, text, name="study.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def bits(a):
    return np.asarray(a, float).view(np.int64)


# ------------------------------------------------------------------------------------------------
# the study file
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, n", [("hardpoint_tolerance", 10000), ("bushing_doe", 256), ("paper_section6", 9)])
def test_bundled_studies_load_by_bare_name(name, n):
    st = load_study(name)
    assert st.name == name and len(design_matrix(st)) == n_variants(st.design, st.factors) == n
    assert Path(st.file).parent.name == "studies"


BAD = [
    ("factors:\n  - {hardpoints: all, axes: [x, w], tolerance_mm: 0.5}", "design:\n  type: sobol\n  samples: 8\n  seed: 1",
     "factors[0].axes[1]", "the text 'w'"),
    ("factors:\n  - {hardpoint: XYZ, axis: z, tolerance_mm: 0.5}", "design:\n  type: sobol\n  samples: 8\n  seed: 1",
     "factors[0].hardpoint", "the unknown hardpoint 'XYZ'"),
    ("factors:\n  - {bushing_rate: UAFc, scale: [0, 2]}", "design:\n  type: sobol\n  samples: 8\n  seed: 1",
     "factors[0].scale", "a lowest value of 0.0"),
    ("factors:\n  - {hardpoint: UAFc, axis: z, tolerance_mm: 0.5}", "design:\n  type: sobol\n  samples: 10\n  seed: 1",
     "design.samples", "10 samples"),
    ("factors:\n  - {hardpoint: UAFc, axis: z, tolerance_mm: 0.5}", "design:\n  type: monte_carlo\n  samples: 10",
     "design", "no seed"),
    ("factors:\n  - {anti_roll_bar_rate: front, scale: [0.5, 2]}", "design:\n  type: sobol\n  samples: 8\n  seed: 1",
     "factors[0].anti_roll_bar_rate", "expected a model with an anti-roll bar"),
    ("factors:\n  - {hardpoint: UAFc, axis: z, tolernce_mm: 0.5}", "design:\n  type: sobol\n  samples: 8\n  seed: 1",
     "factors[0].tolernce_mm", "did you mean 'tolerance_mm'"),
]


@pytest.mark.parametrize("factors, design, field, found", BAD)
def test_bad_study_is_one_error_with_file_line_and_field(tmp_path, factors, design, field, found):
    # the entries above are written as the file shows them; small_study adds the headers
    text = small_study(textwrap.dedent(factors.split("\n", 1)[1]), textwrap.dedent(design.split("\n", 1)[1]))
    p = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_study(p)
    err = e.value
    assert err.file == str(p) and err.field == field and found in str(err), str(err)
    # the line is the one that holds the field (or its mapping)
    lines = text.splitlines()
    key = field.rsplit(".", 1)[-1].split("[")[0]
    assert key in lines[err.line - 1] or field.split(".")[0] in lines[err.line - 1], (err.line, str(err))


def test_bad_response_names_the_gradient_and_the_line(tmp_path):
    text = small_study("- {hardpoint: UAFc, axis: z, tolerance_mm: 0.5}", "type: sobol\nsamples: 8\nseed: 1",
                       extra_responses=", bump_steer")
    with pytest.raises(ConfigError) as e:
        load_study(write(tmp_path, text))
    assert e.value.field == "evaluate[0].responses[3]" and "does not report" in str(e.value)
    assert "bump_steer" in text.splitlines()[e.value.line - 1]
    text = small_study("- {hardpoint: UAFc, axis: z, tolerance_mm: 0.5}", "type: sobol\nsamples: 8\nseed: 1",
                       extra_responses=", {channel: dToe_deg, step: statik}")
    with pytest.raises(ConfigError, match=r"step: found the step label 'statik'.*did you mean 'static'"):
        load_study(write(tmp_path, text))


def test_cli_bad_study_exits_2_with_one_line(tmp_path, capsys):
    p = write(tmp_path, small_study("- {hardpoint: XYZ, axis: z, tolerance_mm: 0.5}", "type: sobol\nsamples: 8\nseed: 1"))
    assert main(["study", str(p), "--serial", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"virtual-kc: error: {p}:") and "XYZ" in err[0]


# ------------------------------------------------------------------------------------------------
# designs
# ------------------------------------------------------------------------------------------------
def _design(tmp_path, factors, design):
    return design_matrix(load_study(write(tmp_path, small_study(factors, design))))


TWO = "- {hardpoint: UAFc, axis: z, tolerance_mm: 0.5}\n- {bushing_rate: chassis, scale: [0.5, 2.0]}"


def test_latin_hypercube_has_one_sample_per_stratum(tmp_path):
    X = _design(tmp_path, TWO, "type: latin_hypercube\nsamples: 50\nseed: 3")
    for j, (lo, hi) in enumerate([(-0.5, 0.5), (0.5, 2.0)]):
        strata = np.floor((X[:, j] - lo) / (hi - lo) * 50).astype(int)
        assert sorted(strata) == list(range(50))
    assert np.array_equal(X, _design(tmp_path, TWO, "type: latin_hypercube\nsamples: 50\nseed: 3"))
    assert not np.array_equal(X, _design(tmp_path, TWO, "type: latin_hypercube\nsamples: 50\nseed: 4"))


def test_monte_carlo_normal_has_the_tolerance_at_three_sigma(tmp_path):
    X = _design(tmp_path, TWO, "type: monte_carlo\ndistribution: normal\nsamples: 4000\nseed: 1")
    assert abs(X[:, 0].mean()) < 0.01 and abs(X[:, 0].std() - 0.5 / 3) < 0.006
    assert abs(X[:, 1].mean() - 1.25) < 0.02 and abs(X[:, 1].std() - 0.75 / 3) < 0.01
    U = _design(tmp_path, TWO, "type: monte_carlo\nsamples: 4000\nseed: 1")
    assert U[:, 0].min() >= -0.5 and U[:, 0].max() <= 0.5 and abs(U[:, 0].std() - 1 / math.sqrt(12)) < 0.01


def test_sobol_full_factorial_one_at_a_time_and_saltelli_layouts(tmp_path):
    S = _design(tmp_path, TWO, "type: sobol\nsamples: 64\nseed: 2")
    assert S.shape == (64, 2) and np.all((S[:, 0] >= -0.5) & (S[:, 0] <= 0.5))
    # a scrambled Sobol net: every half and every quarter of each axis holds exactly its share
    for k in (2, 4):
        assert np.all(np.bincount(np.floor((S[:, 0] + 0.5) * k).astype(int), minlength=k) == 64 // k)
    F = _design(tmp_path, TWO, "type: full_factorial\nlevels: 3")
    assert F.shape == (9, 2) and sorted(set(F[:, 0])) == [-0.5, 0.0, 0.5] and sorted(set(F[:, 1])) == [0.5, 1.25, 2.0]
    assert len({tuple(r) for r in F}) == 9
    O = _design(tmp_path, TWO, "type: one_at_a_time\nlevels: 3")
    assert O.tolist() == [[0, 1], [-0.5, 1], [0.5, 1], [0, 0.5], [0, 1.25], [0, 2.0]]
    A = _design(tmp_path, TWO, "type: saltelli\nsamples: 8\nseed: 2")
    assert A.shape == (8 * 4, 2)
    blocks = A.reshape(8, 4, 2)  # A, AB_1, AB_2, B per base point
    assert np.array_equal(blocks[:, 1, 1], blocks[:, 0, 1]) and np.array_equal(blocks[:, 1, 0], blocks[:, 3, 0])
    assert np.array_equal(blocks[:, 2, 0], blocks[:, 0, 0]) and np.array_equal(blocks[:, 2, 1], blocks[:, 3, 1])


def test_sobol_indices_and_src_of_a_linear_function(tmp_path):
    # y = 3 x1 + x2 + 0 x3 on uniform factors of equal range: S1 = ST = 9/10, 1/10, 0
    three = TWO + "\n- {hardpoint: UARc, axis: z, tolerance_mm: 0.5}"
    text = small_study(three.replace("{bushing_rate: chassis, scale: [0.5, 2.0]}",
                                     "{hardpoint: UAFc, axis: x, tolerance_mm: 0.5}"),
                       "type: saltelli\nsamples: 4096\nseed: 5")
    X = design_matrix(load_study(write(tmp_path, text)))
    y = 3 * X[:, 0] + X[:, 1]
    s = sobol_indices(y, 3)
    assert np.allclose(s["S1"], [0.9, 0.1, 0.0], atol=0.02) and np.allclose(s["ST"], [0.9, 0.1, 0.0], atol=0.02)
    coef, r2 = src(X, y)
    assert np.allclose(coef, [3 / math.sqrt(10), 1 / math.sqrt(10), 0], atol=0.01) and r2 > 0.999999


# ------------------------------------------------------------------------------------------------
# variants
# ------------------------------------------------------------------------------------------------
def test_hardpoint_variant_equals_the_model_with_the_moved_hardpoint_in_yaml():
    base = load_model("double_wishbone.yaml")
    moved = base.with_parts(hardpoints={"TRw": base.hardpoints["TRw"] + np.array([0.3, -0.2, 0.5])})
    text = base.source_text.replace("TRw:  [100, 660, 450]", "TRw:  [100.3, 659.8, 450.5]")
    assert text != base.source_text
    ref = model_from_text(text, base.file)
    for k in ("ref_mm", "bushing_pos_mm", "bushing_rel_mm", "side_inv_len", "rod_axis_rel_mm"):
        assert np.allclose(getattr(moved.layout, k), getattr(ref.layout, k), rtol=0, atol=1e-12), k
    load = LoadCase.at_wheel(base, force_N=(0, -4000, 4709))
    a, b = solve(moved, load), solve(ref, load)
    assert a.converged and b.converged
    assert abs(a.channels["dToe_deg"] - b.channels["dToe_deg"]) < 1e-10
    with pytest.raises(ValueError, match="spring rod 'spring'"):
        base.with_parts(hardpoints={"Sw": base.hardpoints["Sc"]})


def test_rate_and_preload_variants_follow_the_physics(tmp_path):
    text = small_study("- {spring_rate: spring, scale: [0.5, 2]}\n- {spring_preload: spring, tolerance_N: 200}\n"
                       "- {bushing_rate: chassis, scale: [0.5, 2]}",
                       "type: full_factorial\nlevels: 2").replace("double_wishbone.yaml",
                                                                    "double_wishbone_nonlinear.yaml")
    st = load_study(write(tmp_path, text))
    vb = VariantBuilder(st)
    base = st.model
    # the spring rate scales the spring, not its bump stop: the same curve as the sequences'
    # rod_rate_scale parameter (which re-reads the YAML)
    seq = sequence_from_data(yaml.safe_load(
        "name: p\nparameters: {s: {rod_rate_scale: {rod: spring}}}\nphases: [{name: a, steps: [{s: 2}]}]"), "<t>")
    ref = ModelVariants(base, seq).get({"s": 2.0}).spring_rod("spring").axial
    mine = vb.build([2.0, 0.0, 1.0]).spring_rod("spring").axial
    u = np.array([-30.0, 0.0, 10.0, 39.0, 45.0, 60.0])
    assert np.array_equal(mine(u), ref(u)) and mine(45.0) != 2 * base.spring_rod("spring").axial(45.0)
    # chassis bushing scale = SuspensionModel.with_bushing_scale
    a = vb.build([1.0, 0.0, 2.0])
    b = base.with_bushing_scale(2.0, "chassis")
    assert np.array_equal(a.layout.bushing_curves.coeffs, b.layout.bushing_curves.coeffs)
    # preload: more spring preload pushes the wheel down at the static load (a 60 N/mm spring
    # over the lower arm lever: ~1.8 mm per 100 N, see the README)
    static = LoadCase.at_wheel(base, force_N=(0, 0, 4709))
    z0 = solve(vb.build([1.0, 0.0, 1.0]), static).channels["dZ_mm"]
    z1 = solve(vb.build([1.0, 100.0, 1.0]), static).channels["dZ_mm"]
    assert 1.0 < z0 - z1 < 3.0
    assert vb.build([1.0, 0.0, 1.0]).layout.rod_preload_N[0] == base.layout.rod_preload_N[0]


def test_a_variant_that_cannot_be_built_or_solved_is_a_row_with_its_message(tmp_path):
    text = small_study("- {bushing_rate: UAFc, scale: [0.01, 1.99]}",
                       "type: monte_carlo\ndistribution: normal\nsigmas: 1\nsamples: 12\nseed: 1")
    st = load_study(write(tmp_path, text))
    X = design_matrix(st)
    cols = evaluate_chunk(st.source, 0, 0, X)
    bad = X[:, 0] <= 0
    assert bad.any() and (~bad).any()
    for i in range(12):
        if bad[i]:
            assert not cols["converged"][i] and "not positive" in cols["message"][i]
            assert math.isnan(cols["lateral_steer_deg_per_kN"][i])
        else:
            assert cols["converged"][i] and cols["message"][i] == "" and math.isfinite(cols["lateral_steer_deg_per_kN"][i])
    assert cols["variant"] == list(range(12))


# ------------------------------------------------------------------------------------------------
# nominal = a plain run; paper Section 6 = the sensitivity sequence
# ------------------------------------------------------------------------------------------------
def _plain_run_gradients(seq, model=None):
    from virtual_kc.apps.run import run_sequence
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        out = run_sequence(seq, model=model, out_dir=Path(d) / "run", mcap=False, rerun=None, plots=False,
                           progress=False)
    assert out.exit_code == 0
    return {k: g["value"] for k, g in out.summary["gradients"].items()}


def test_nominal_variant_equals_a_plain_run(tmp_path):
    # LAW.x at -0.5, 0, +0.5: the nominal variant is the second of its chunk (warm-started from
    # the first) and is also evaluated on its own from the design state
    text = small_study("- {hardpoint: LAW, axis: x, values_mm: [-0.5, 0.0, 0.5]}", "type: full_factorial", chunk=10)
    p = write(tmp_path, text)
    out = run_study(p, backend="serial", out_dir=tmp_path / "out", progress=False, report=False)
    seq_file = write(tmp_path, yaml.safe_dump(yaml.safe_load(FORCES.replace("\n      ", "\n"))), "forces.yaml")
    ref = _plain_run_gradients(str(seq_file), "double_wishbone.yaml")
    data = read_dataset(out.out_dir)
    for key in ("lateral_steer_deg_per_kN", "lateral_camber_deg_per_kN", "brake_steer_deg_per_kN"):
        assert abs(out.summary["nominal"]["responses"][key] - ref[key]) <= 1e-9
        assert abs(data[key][1] - ref[key]) <= 1e-9
        assert data[key][0] != data[key][2]  # the hardpoint moved something
    # physics: moving the lower ball joint fore-aft changes lateral steer by a smooth, nearly
    # linear amount (central difference = one-sided differences within 2 %)
    y = data["lateral_steer_deg_per_kN"]
    assert abs((y[2] - y[1]) - (y[1] - y[0])) < 0.02 * abs(y[2] - y[0])


def test_bundled_hardpoint_tolerance_nominal_equals_its_plain_runs():
    st = load_study("hardpoint_tolerance")
    nominal = evaluate_chunk(st.source, -1, -1, np.zeros((1, len(st.factors))))
    for ev in st.evaluations:
        ref = _plain_run_gradients(ev.sequence, st.model)
        for r in ev.responses:
            assert abs(nominal[r.name][0] - ref[r.gradient]) <= 1e-9, r.name
    # the README's values of the long sequences, within the short sweeps' nonlinearity
    assert abs(nominal["lateral_steer_deg_per_kN"][0] - 0.273) < 0.003
    assert abs(nominal["bump_steer_deg_per_m"][0] - 23.9) < 0.5


def test_paper_section6_reproduces_the_sensitivity_sequence():
    st = load_study("paper_section6")
    X = design_matrix(st)
    cols = evaluate_chunk(st.source, 0, 0, X)
    assert all(cols["converged"])
    seq = load_sequence("sensitivity")
    rows = [row_of(s) for s in iter_steps(None, seq, compliance=False)]
    fits = fit_all([resolve(r, seq, 1) for r in seq.reports], rows)
    n = 0
    for key, g in fits.items():
        by_k = {e["K"]: e["value"] for e in g["groups"]}
        for K, v in zip(X[:, 0], cols[key]):
            ref = [val for k, val in by_k.items() if abs(k - K) < 1e-12]
            assert len(ref) == 1 and abs(v - ref[0]) <= 1e-9, (key, K, v, ref)
            n += 1
    assert n == 4 * 9
    # Fig. 16: a larger K (harder progression) makes the track compliance at the contact patch smaller
    t = np.array(cols["longitudinal_track_mm_per_kN"])
    assert abs(t[-1]) < abs(t[0])


# ------------------------------------------------------------------------------------------------
# outputs, resume
# ------------------------------------------------------------------------------------------------
def test_outputs_dataset_summary_report_and_resume(tmp_path, capsys):
    text = small_study("- {hardpoints: [TRc, TRw], axes: [z], tolerance_mm: 0.5}", "type: latin_hypercube\nsamples: 30\nseed: 1",
                       chunk=10)
    p = write(tmp_path, text)
    out_dir = tmp_path / "out"
    assert main(["study", str(p), "--serial", "--out", str(out_dir), "--progress", "off"]) == 0
    assert "30/30 variants converged" in capsys.readouterr().out
    files = sorted(x.name for x in (out_dir / "variants").iterdir())
    assert files == [f"chunk-{c:06d}.parquet" for c in range(3)]
    for f in ("summary.json", "report.html", "plots/tornado.png", "plots/scatter_matrix.png", "study.yaml"):
        assert (out_dir / f).is_file(), f
    import json
    import pyarrow.parquet as pq
    s = json.loads((out_dir / "summary.json").read_text())
    table = pq.read_table(out_dir / "variants")  # the folder reads as one dataset
    assert table.num_rows == 30 and sorted(table.column("variant").to_pylist()) == list(range(30))
    assert {"TRc.z_mm", "TRw.z_mm", "lateral_steer_deg_per_kN", "converged", "iterations", "message"} <= set(
        table.column_names)
    e = s["responses"]["lateral_steer_deg_per_kN"]
    y = table.column("lateral_steer_deg_per_kN").to_numpy()
    assert abs(e["stats"]["mean"] - y.mean()) < 1e-12 and e["stats"]["percentiles"]["p50"] == pytest.approx(np.median(y))
    assert e["src_r2"] > 0.99  # +-0.5 mm: the response is linear in the factors
    before = read_dataset(out_dir)
    # an existing folder is refused without --resume; with it only the missing chunk runs
    assert main(["study", str(p), "--serial", "--out", str(out_dir)]) == 2
    assert "--resume" in capsys.readouterr().err
    chunk_path(out_dir, 1).unlink()
    out = run_study(p, backend="serial", out_dir=out_dir, resume=True, progress=False, report=False)
    assert (out.chunks_run, out.chunks_skipped) == (1, 2)
    after = read_dataset(out_dir)
    for k, v in before.items():
        assert np.array_equal(v, after[k]), k
    # resuming into a folder of another study is refused
    write(tmp_path, text.replace("seed: 1", "seed: 2"))
    with pytest.raises(StudyOutputError, match="another study"):
        run_study(p, backend="serial", out_dir=out_dir, resume=True, progress=False, report=False)


def test_bushing_doe_ranks_the_bushings_physically(tmp_path):
    st = load_study("bushing_doe")
    X = design_matrix(st)[:64]
    cols = evaluate_chunk(st.source, 0, 0, X)
    assert all(cols["converged"])
    names = [f.name for f in st.factors]
    c, r2 = src(X, np.array(cols["lateral_compliance_mm_per_kN"]))
    # stiffer chassis bushings never make the wheel more compliant laterally
    assert all(v < 0.05 for v in c), dict(zip(names, c))
    # the lower arm carries most of the lateral force (Table 1: its chassis pivots are lower,
    # closer to the contact patch): its bushings dominate lateral compliance
    top2 = {names[i] for i in np.argsort(c)[:2]}
    assert top2 & {"LAFc.rate_scale", "LARc.rate_scale"}, dict(zip(names, c))


# ------------------------------------------------------------------------------------------------
# engines: local cluster, an existing cluster, a killed worker
# ------------------------------------------------------------------------------------------------
def _serial(p, tmp_path):
    out = run_study(p, backend="serial", out_dir=tmp_path / "serial", progress=False, report=False)
    return read_dataset(out.out_dir)


def _assert_identical(a, b):
    assert sorted(a) == sorted(b)
    for k in a:
        if a[k].dtype.kind == "f":
            assert np.array_equal(bits(a[k]), bits(b[k])), k
        else:
            assert np.array_equal(a[k], b[k]), k


@pytest.mark.slow
def test_default_local_cluster_is_bit_identical_to_serial(tmp_path):
    text = small_study("- {hardpoints: [UAFc, TRw], axes: [y, z], tolerance_mm: 0.5}",
                       "type: sobol\nsamples: 32\nseed: 1", chunk=8)
    p = write(tmp_path, text)
    proc = subprocess.run([str(BIN / "virtual-kc"), "study", str(p), "--out", str(tmp_path / "local"), "--no-plots"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "local cluster of" in proc.stdout
    _assert_identical(read_dataset(tmp_path / "local"), _serial(p, tmp_path))


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args, log):
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc):
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=10)
        except (subprocess.TimeoutExpired, ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


def _wait_for_workers(address, n, timeout=90):
    from dask.distributed import Client
    with Client(address, timeout="30s") as c:
        c.wait_for_workers(n, timeout=timeout)


@pytest.mark.slow
def test_existing_cluster_and_a_killed_worker(tmp_path):
    """A scheduler and two workers as separate processes, as on a cluster: the study matches
    --serial bit for bit; then one worker is killed mid-study and every variant is there once."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "dask.log", "w")
    procs = []
    try:
        procs.append(_start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                             "--no-dashboard"], log))
        worker = [str(BIN / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                  "--host", "127.0.0.1", "--no-nanny"]
        procs.append(_start(worker, log))
        procs.append(_start(worker, log))
        _wait_for_workers(address, 2)
        # 1. the same study on the cluster and serially: the same bits
        text = small_study("- {hardpoints: [UAFc, TRw], axes: [y, z], tolerance_mm: 0.5}",
                           "type: sobol\nsamples: 32\nseed: 1", chunk=8)
        p = write(tmp_path, text)
        proc = subprocess.run([str(BIN / "virtual-kc"), "study", str(p), "--scheduler", address, "--out",
                               str(tmp_path / "cluster"), "--no-plots"], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        _assert_identical(read_dataset(tmp_path / "cluster"), _serial(p, tmp_path))
        # 2. kill one worker while chunks remain
        text2 = small_study("- {hardpoints: [UAFc, TRw], axes: [y, z], tolerance_mm: 0.5}",
                            "type: latin_hypercube\nsamples: 240\nseed: 9", chunk=12)
        p2 = write(tmp_path, text2, "study2.yaml")
        out2 = tmp_path / "killed"
        run = subprocess.Popen([str(BIN / "virtual-kc"), "study", str(p2), "--scheduler", address, "--out", str(out2),
                                "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and not list((out2 / "variants").glob("*.parquet")):
                time.sleep(0.05)
            written_at_kill = len(list((out2 / "variants").glob("*.parquet")))
            assert 1 <= written_at_kill < 20, written_at_kill
            os.killpg(procs[1].pid, signal.SIGKILL)
            procs[1].wait(timeout=10)
            stdout, _ = run.communicate(timeout=300)
        finally:
            if run.poll() is None:
                run.kill()
                run.wait()
        assert run.returncode == 0, stdout
        data = read_dataset(out2)
        assert np.array_equal(np.sort(data["variant"]), np.arange(240))  # every variant exactly once
        assert len(list((out2 / "variants").glob("*.parquet"))) == 20
        assert data["converged"].all()
        _assert_identical(data, _serial(p2, tmp_path / "s2"))
    finally:
        for pr in reversed(procs):
            _stop(pr)
        log.close()


def test_dask_and_pyarrow_are_not_imported_with_virtual_kc():
    code = ("import sys, virtual_kc, virtual_kc.cli, virtual_kc.study, virtual_kc.study.evaluate; "
            "print(sorted(m for m in ('dask', 'distributed', 'pyarrow') if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "[]", p.stdout + p.stderr


def test_a_variant_that_does_not_converge_keeps_its_other_responses(tmp_path):
    text = """
name: overload_study
model: double_wishbone.yaml
evaluate:
  - sequence:
      name: over
      base: {Fz_N: 4709}
      phases:
        - name: p
          steps:
            - {label: fine, Fy_N: -1000}
            - {label: too_much, Fy_N: -60000}    # beyond the ~34 kN the linear model can carry
    responses:
      - {channel: dToe_deg, step: fine, name: toe_fine_deg}
      - {channel: dToe_deg, step: too_much, name: toe_over_deg}
factors:
  - {hardpoint: TRw, axis: z, values_mm: [-0.5, 0.5]}
design: {type: full_factorial}
"""
    st = load_study(write(tmp_path, text))
    cols = evaluate_chunk(st.source, 0, 0, design_matrix(st))
    for i in range(2):
        assert not cols["converged"][i]
        assert "over/too_much: did not converge" in cols["message"][i]
        assert math.isfinite(cols["toe_fine_deg"][i]) and math.isnan(cols["toe_over_deg"][i])
    # the trackrod height moves the toe under lateral force
    assert cols["toe_fine_deg"][0] != cols["toe_fine_deg"][1]


def test_validate_knows_study_files(tmp_path, capsys):
    assert main(["validate", "hardpoint_tolerance", "bushing_doe", "paper_section6"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [o.split()[2] for o in out] == ["hardpoint_tolerance", "bushing_doe", "paper_section6"]
    assert "10000 variants" in out[0] and "36 factors" in out[0]
    p = write(tmp_path, small_study("- {hardpoint: XYZ, axis: z, tolerance_mm: 0.5}", "type: sobol\nsamples: 8\nseed: 1"))
    assert main(["validate", str(p)]) == 2
    assert "XYZ" in capsys.readouterr().err


def test_interrupted_study_keeps_its_chunks_and_resumes(tmp_path):
    text = small_study("- {hardpoints: [TRc, TRw], axes: [z], tolerance_mm: 0.5}",
                       "type: latin_hypercube\nsamples: 120\nseed: 4", chunk=10)
    p = write(tmp_path, text)
    out = tmp_path / "out"
    proc = subprocess.Popen([str(BIN / "virtual-kc"), "study", str(p), "--serial", "--out", str(out), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list((out / "variants").glob("*.parquet"))) < 2:
            time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    kept = sorted((out / "variants").glob("chunk-*.parquet"))
    assert proc.returncode == 143, err
    assert "--resume" in err and 2 <= len(kept) < 12
    assert not list((out / "variants").glob("*.tmp"))  # no half-written chunk
    done = run_study(p, backend="serial", out_dir=out, resume=True, progress=False, report=False)
    assert done.chunks_skipped >= len(kept) and done.chunks_run + done.chunks_skipped == 12
    data = read_dataset(out)
    assert np.array_equal(data["variant"], np.arange(120)) and data["converged"].all()
