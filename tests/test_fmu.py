"""K&C maps and the FMU (issue 31, part 2; docs/fmu.md).

fmpy, an independent FMI 2.0 importer, validates and simulates the FMUs; their outputs equal the
maps' interpolation (the Python reference) to 1e-9 and are checked against the library's full
solves at random states inside the grid: to 0.01 deg (toe, camber) and 0.1 mm (wheel centre) at the
default grid without loads, with loads up to 5 % of the bundled sequences' amplitudes and, through
the load tables, with each bundled sequence's load pattern alone at up to its full amplitude; on a
bundled corner, the bundled axle (a coarser load grid, a looser bound that the slopes alone miss)
and a corner written here (right side, no rack); an axle written here (that corner twice and an
anti-roll bar) checks the coupling of the two wheels' loads. Combined loads (every pattern at
once) meet the targets at a quarter of the amplitudes through the cross tables; at full amplitude
they are held to the bound docs/fmu.md's table measures. With the model's equations in the FMU
(kc_solve.h, parameter use_model_equations) every wrench component at once at full amplitude is
the library's solve to 1e-4 mm and 1e-5 deg, on the corner and the axle written here; the
Jacobian's sparsity pattern the FMU factorises over holds every bundled model's Jacobian.
"""
from __future__ import annotations

import json
import shutil
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from virtual_kc.cli import main  # noqa: E402
from virtual_kc.errors import ConfigError  # noqa: E402
from virtual_kc.maps.fmu import build_fmu, variables  # noqa: E402
from virtual_kc.maps.hermite import spline_operator  # noqa: E402
from virtual_kc.maps.load_tables import AMPLITUDES, CHANNELS, hermite, pattern_matrix  # noqa: E402
from virtual_kc.maps.maps import (OUTPUTS, grid_axes, held_slopes, load_grid_axes, output_errors,  # noqa: E402
                                  random_states, read_maps, solve_outputs, tabulate, write_maps)
from virtual_kc.model.loading import load_model, model_from_text  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")

TOE_CAMBER_DEG = 0.01
CENTRE_MM = 0.1
LOAD_FRACTION = 0.05
PATTERN_BOUND = (CENTRE_MM, TOE_CAMBER_DEG)  # mm, deg: one pattern at full amplitude, default grid: the targets
# (docs/fmu.md: with the cubic interpolation along the travels and the rack braking toe is within 0.003 deg)
AXLE_COARSE_BOUND = (0.1, 0.05)  # mm, deg: the axle's 3 x 3 x 3 load grid, both wheels loaded (30 states of braking:
# 0.042 mm, 0.028 deg, the load grid's 60 mm travel cells; the default 7 x 7 x 7 grid meets the targets, docs/fmu.md;
# the slopes alone: 5.8 mm, 1.7 deg)
COMBINED_FULL = (2.0, 0.4, 0.15)  # mm, toe deg, camber deg: every pattern at once at full amplitude, the corner
# (300 states: 1.16 mm, 0.23 deg, 0.072 deg; the channels superposed without the cross tables 6.0, 2.7, 1.2)
SEQUENCE_CHANNELS = ("Fx_cp_N", "Fx_hub_N", "Fy_cp_N", "Fz_cp_N", "Mz_Nm")  # braking, traction, lateral, wheel load, aligning


def pattern_states(maps, n, channels, seed, fraction=1.0):
    """``n`` random points inside the grid with, on every wheel, the load channels ``channels``
    uniform in +-fraction x their amplitude (the others zero), as wheel-centre wrenches."""
    rng = np.random.default_rng(seed)
    lo = np.array([a.values[0] for a in maps.axes])
    hi = np.array([a.values[-1] for a in maps.axes])
    pts = rng.uniform(lo, hi, (n, len(maps.axes)))
    idx = [CHANNELS.index(c) for c in channels]
    loads = np.zeros((n, 6 * len(maps.wheels)))
    for k, B in enumerate(maps.loads.patterns):
        a = np.zeros((n, 6))
        a[:, idx] = rng.uniform(-1.0, 1.0, (n, len(idx))) * AMPLITUDES[idx] * fraction
        loads[:, 6 * k: 6 * k + 6] = a @ B.T
    return pts, loads

OWN = """\
name: rear_sla_right
description: A right rear short-long-arm corner written for the FMU test, toe link to the chassis (no rack).
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: right
hardpoints:
  TFc: [60, -420, 470]
  TRr: [-170, -430, 475]
  TW:  [-20, -670, 455]
  BFc: [10, -310, 205]
  BRc: [-290, -360, 215]
  BW:  [25, -705, 195]
  TLc: [-150, -380, 250]
  TLw: [-140, -690, 250]
  Cc:  [10, -420, 690]
  Cw:  [-10, -610, 185]
  HC:  [0, -760, 315]
  GC:  [0, -760, 0]
bushing_types:
  body_mount: {x: 1500, y: 2500, z: 3500, rx: 2000, ry: 40000, rz: 40000}
  knuckle_joint: {x: 1800, y: 2600, z: 3600, rx: 200, ry: 4000, rz: 4000}
bodies:
  top_link: {points: [TFc, TRr, TW], reference: TFc}
  bottom_link: {points: [BFc, BRc, BW, Cw], reference: BFc}
  knuckle: {points: [TW, BW, TLw, HC, GC], reference: TW}
spring_rods:
  coil:
    role: spring
    ends: [Cc, Cw]
    axial: {type: linear, rate: 45}
    preload: {force_N: 6000}
  toe_link:
    role: link
    ends: [TLc, TLw]
    axial: {type: linear, rate: 6000}
bushings:
  TFc: {connects: [chassis, top_link], at: TFc, stiffness: body_mount}
  TRr: {connects: [chassis, top_link], at: TRr, stiffness: body_mount}
  TW:  {connects: [top_link, knuckle], at: TW, stiffness: knuckle_joint}
  BFc: {connects: [chassis, bottom_link], at: BFc, stiffness: body_mount}
  BRc: {connects: [chassis, bottom_link], at: BRc, stiffness: body_mount}
  BW:  {connects: [bottom_link, knuckle], at: BW, stiffness: knuckle_joint}
  TLc: {connects: [chassis, toe_link], at: TLc, stiffness: body_mount}
  TLw: {connects: [toe_link, knuckle], at: TLw, stiffness: knuckle_joint}
  Cc:  {connects: [chassis, coil], at: Cc, stiffness: body_mount}
  Cw:  {connects: [bottom_link, coil], at: Cw, stiffness: knuckle_joint}
wheel: {carrier: knuckle, centre: HC, contact_patch: GC, radius_mm: 315, width_mm: 215}
"""


class Slave:
    """One instance of an FMU through fmpy's FMI 2.0 co-simulation interface."""

    def __init__(self, fmu: Path, tmp: Path, equations: bool | None = None):
        """``equations``: the parameter use_model_equations set so (None: its start value)."""
        md = fmpy.read_model_description(str(fmu))
        self.unzipped = fmpy.extract(str(fmu), unzipdir=str(tmp / "unzipped"))
        self.inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        self.outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipped,
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName="kc")
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        if equations is not None:
            self.s.setBoolean([0], [equations])
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()
        self.t = 0.0

    def step(self, u) -> np.ndarray:
        self.s.setReal([v.valueReference for v in self.inputs], [float(x) for x in u])
        self.s.doStep(self.t, 0.001)
        self.t += 0.001
        return np.array(self.s.getReal([v.valueReference for v in self.outputs]))

    def status(self) -> tuple:
        """(solve_status, solve_iterations) of an FMU with the model's equations."""
        return tuple(self.s.getInteger([0, 1]))

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def _check_fmu(maps, fmu: Path, tmp: Path, model, n_states: int, seed: int, pattern_bound=PATTERN_BOUND):
    """fmpy validates and simulates the FMU (with the model's equations in it: switched off); its
    outputs equal the maps' interpolation (the C code is the Python reference's arithmetic) and
    agree with full solves to the targets (with no load and 5 % loads), and to ``pattern_bound``
    (mm, deg) with each bundled sequence's load pattern alone at up to its full amplitude, where the
    slopes alone miss the wheel centre beyond the bound and five times as far."""
    assert validate_fmu(str(fmu)) == []
    has_equations = any(v.name == "use_model_equations" for v in fmpy.read_model_description(str(fmu)).modelVariables)
    names = [v[1] for v in variables(maps)]
    n_ax = len(maps.axes)
    ins = names[: n_ax + 6 * len(maps.wheels)]
    outs = names[n_ax + 6 * len(maps.wheels):]
    # fmpy.simulate_fmu: a ramp of every input, the recorded inputs and outputs at every point
    lo = np.array([a.values[0] for a in maps.axes])
    hi = np.array([a.values[-1] for a in maps.axes])
    sig = np.zeros(2, dtype=[("time", float)] + [(n, float) for n in ins])
    sig["time"] = [0.0, 1.0]
    for k, n in enumerate(ins):
        a = lo[k] if k < n_ax else 0.0
        b = hi[k] if k < n_ax else 200.0 * (1 + k % 3)
        sig[n] = [a, b]
    res = fmpy.simulate_fmu(str(fmu), input=sig, stop_time=1.0, step_size=0.05, output_interval=0.05,
                            output=ins + outs, start_values={"use_model_equations": False} if has_equations else {})
    assert len(res) >= 20
    for row in res[:: 5]:
        u = np.array([row[n] for n in ins])
        y = np.array([row[n] for n in outs])
        assert np.allclose(y, maps.interpolate(u[:n_ax], u[n_ax:]), rtol=0, atol=1e-9)
    # full solves at random states
    slave = Slave(fmu, tmp, equations=False if has_equations else None)
    try:
        # outside the grid every axis is clamped to its end node (docs/fmu.md)
        beyond = np.where(np.arange(n_ax) % 2 == 0, hi + 25.0, lo - 25.0)
        load = np.linspace(-50.0, 50.0, 6 * len(maps.wheels))
        assert np.allclose(slave.step(np.concatenate([beyond, load])),
                           maps.interpolate(np.clip(beyond, lo, hi), load), rtol=0, atol=1e-9)
        cases = [(random_states(maps, n_states // 2, 0.0, seed=seed), (CENTRE_MM, TOE_CAMBER_DEG), None),
                 (random_states(maps, n_states - n_states // 2, LOAD_FRACTION, seed=seed),
                  (CENTRE_MM, TOE_CAMBER_DEG), None)]
        cases += [(pattern_states(maps, max(n_states // 4, 6), [c], seed + i), pattern_bound, c)
                  for i, c in enumerate(SEQUENCE_CHANNELS)]
        slopes_only = replace(maps, loads=None)
        for (pts, loads), (b_mm, b_deg), channel in cases:
            got = np.array([slave.step(np.concatenate([p, ld])) for p, ld in zip(pts, loads)])
            assert np.allclose(got, [maps.interpolate(p, ld) for p, ld in zip(pts, loads)], rtol=0, atol=1e-9)
            exact = np.array([solve_outputs(model, p, ld)[0] for p, ld in zip(pts, loads)])
            err = output_errors(maps, got, exact)
            assert err["toe_deg"].max() <= b_deg, (channel, err["toe_deg"].max())
            assert err["camber_deg"].max() <= b_deg, (channel, err["camber_deg"].max())
            assert err["centre_mm"].max() <= b_mm, (channel, err["centre_mm"].max())
            if channel == "Fx_cp_N":  # braking: the slopes alone (no load tables) miss it by far
                lin = output_errors(maps, [slopes_only.interpolate(p, ld) for p, ld in zip(pts, loads)], exact)
                assert lin["centre_mm"].max() > max(b_mm, 5 * err["centre_mm"].max()), lin
                assert lin["toe_deg"].max() > b_deg, lin
            # the quaternion is the wheel frame's: the FMU's rotates like the solve's, to the same order
            no = len(OUTPUTS)
            for w in range(len(maps.wheels)):
                qa = got[:, w * no + 3: w * no + 7]
                qe = exact[:, w * no + 3: w * no + 7]
                angle_deg = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(qa * qe, axis=1)), 0, 1)))
                assert angle_deg.max() <= 2 * b_deg + 0.01, (channel, angle_deg.max())
    finally:
        slave.close()


@pytest.fixture(scope="module")
def corner(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("corner")
    model = load_model("double_wishbone.yaml")
    maps = tabulate(model)
    fmu = build_fmu(maps, tmp / "kc.fmu")
    return model, maps, fmu, tmp


def test_corner_maps_match_solves_at_the_nodes(corner):
    """At a node the maps hold the node solve: the interpolation returns it exactly, and a node
    solve under a small wheel-centre load moves as the slopes say (first order)."""
    model, maps, _, _ = corner
    assert [a.name for a in maps.axes] == ["wheel_travel_mm", "rack_mm"]
    assert maps.shape == (13, 13)
    node = maps.nodes()[100]
    exact, _ = solve_outputs(model, node)
    assert np.allclose(maps.interpolate(node), exact, rtol=0, atol=1e-9)
    load = np.array([60.0, -40.0, 20.0, 5.0, -8.0, 2.0])
    loaded, _ = solve_outputs(model, node, load)
    lin = maps.interpolate(node, load)
    step = np.abs(loaded - exact).max()
    assert step > 0.01  # the load moves the wheel measurably
    assert np.abs(lin - loaded).max() < 0.02 * step  # and the slopes predict it to first order
    # the travel is held: a vertical force at the contact patch goes into the pad (the slopes move
    # the wheel by its 1e6 N/mm only), while the suspension's own compliance lets it move freely
    n = 100
    y0 = maps.values[n]
    wc, cp = y0[:3], exact[:3] + (model.hardpoints[model.wheel.contact_patch] - model.hardpoints[model.wheel.centre])
    F = np.array([0.0, 0.0, 4709.0])
    M_Nm = np.cross(cp - wc, F) / 1000.0
    W = np.concatenate([F, M_Nm])
    held = maps.slopes[n][:3] @ W
    own = maps.compliance[n][:3] @ np.concatenate([F, M_Nm * 1000.0])
    assert np.abs(held).max() < 0.05 and abs(own[2]) > 20.0, (held, own)


def test_corner_maps_are_the_bounce_sequence(corner):
    """The maps drive travel as the bounce sequence does: at its steps (rack 0) the maps return
    the sequence's wheel channels, to the solver's tolerance at the nodes (every 10 mm) and to the
    targets between them (its 5 mm steps)."""
    from virtual_kc.kc.runner import iter_steps
    _, maps, _, _ = corner
    model = load_model("double_wishbone.yaml")
    n_node = n_mid = 0
    for st in iter_steps(model, "bounce.yaml", compliance=False):
        z = st.inputs["wheel_travel_mm"]
        y = maps.interpolate([z, 0.0])
        got = {c: y[OUTPUTS.index(c)] for c in ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")}
        on_node = abs(z / 10.0 - round(z / 10.0)) < 1e-9
        n_node += on_node
        n_mid += not on_node
        for c, v in got.items():
            tol = 1e-6 if on_node else (CENTRE_MM if c.endswith("_mm") else TOE_CAMBER_DEG)
            assert abs(v - st.channels[c]) <= tol, (z, c, v, st.channels[c])
    assert n_node >= 13 and n_mid >= 12


def test_corner_fmu_validates_simulates_and_agrees_with_solves(corner):
    model, maps, fmu, tmp = corner
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
    ident = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    assert {"modelDescription.xml", "sources/kc_fmu.c", "sources/kc_data.h", f"binaries/linux64/{ident}.so"} <= names
    _check_fmu(maps, fmu, tmp, model, 60, seed=1)


def test_error_falls_with_the_grid(corner):
    """Interpolation error against full solves (no load): the default grid beats a coarse one by
    far more than the cell ratio (the cubic interpolation is of the fourth order in the cell)."""
    model, fine, _, _ = corner
    coarse = tabulate(model, grid_axes(model, travel_nodes=4, rack_nodes=4), load_levels=0)
    pts, _ = random_states(fine, 30, 0.0, seed=5)
    exact = np.array([solve_outputs(model, p)[0] for p in pts])
    e_fine = output_errors(fine, [fine.interpolate(p) for p in pts], exact)
    e_coarse = output_errors(coarse, [coarse.interpolate(p) for p in pts], exact)
    for k in ("centre_mm", "toe_deg", "camber_deg"):
        assert e_coarse[k].max() > 16 * e_fine[k].max(), k


def test_axle_export_fmu_cli_and_maps(tmp_path, capsys):
    """The bundled axle through the command line, default grid, a coarse load grid (3 x 3 x 3, to
    keep the test short: the default one's errors are docs/fmu.md's): both wheels' travels and the
    rack are axes; the FMU holds the model's equations and solves them by default: fmpy validates
    it and simulates it, the library's answers; with the equations switched off it is the maps'
    FMU, fmpy simulates that too; the maps read back are what was tabulated."""
    fmu = tmp_path / "axle.fmu"
    assert main(["export-fmu", "--model", "double_wishbone_axle.yaml", "--out", str(fmu),
                 "--maps-out", str(tmp_path / "maps"), "--load-travel-nodes", "3", "--load-rack-nodes", "3"]) == 0
    out = capsys.readouterr().out
    assert "2197 nodes" in out and "load tables: 5 levels per channel on 3 x 3 x 3 nodes" in out
    assert "with the model's equations, solved at every step" in out
    md = fmpy.read_model_description(str(fmu))
    assert [v.start for v in md.modelVariables if v.name == "use_model_equations"] == ["true"]
    maps = read_maps(tmp_path / "maps")
    grid = json.loads((tmp_path / "maps" / "grid.json").read_text())
    assert [a["name"] for a in grid["axes"]] == ["front_left.wheel_travel_mm", "front_right.wheel_travel_mm", "rack_mm"]
    model = load_model("double_wishbone_axle.yaml")
    # the anti-roll bar couples the wheels: the right wheel's travel moves the left wheel's centre
    a = maps.interpolate([30.0, -30.0, 0.0])
    b = maps.interpolate([30.0, 30.0, 0.0])
    assert abs(a[2] - b[2]) > 0.01 or abs(a[1] - b[1]) > 0.01
    # as exported: fmpy simulates the model's equations, both wheels' full braking and lateral
    # loads at once (where the maps miss by millimetres) on a travel ramp: the library's answers
    assert validate_fmu(str(fmu)) == []
    ins = [v.name for v in md.modelVariables if v.causality == "input"]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    sig = np.zeros(2, dtype=[("time", float)] + [(n, float) for n in ins])
    sig["time"] = [0.0, 1.0]
    sig["front_left.wheel_travel_mm"] = [-40.0, 50.0]
    sig["front_right.wheel_travel_mm"] = [30.0, -50.0]
    sig["rack_mm"] = [-10.0, 15.0]
    for w in ("front_left.", "front_right."):  # 6 kN braking and 4 kN lateral at the contact patch
        sig[w + "Fx_wc_N"] = [0.0, -6000.0]
        sig[w + "Fy_wc_N"] = [0.0, 4000.0]
        sig[w + "Mx_wc_Nm"] = [0.0, 1280.0]
        sig[w + "My_wc_Nm"] = [0.0, 1920.0]
    res = fmpy.simulate_fmu(str(fmu), input=sig, stop_time=1.0, step_size=0.05, output_interval=0.05,
                            output=ins + outs)
    assert len(res) >= 20 and set(res["solve_status"]) == {1}
    got, exact, by_maps = [], [], []
    for row in res[4::5]:
        u = np.array([row[n] for n in ins])  # the inputs the FMU had when these outputs were recorded
        exact.append(solve_outputs(model, u[:3], u[3:])[0])
        got.append([row[n] for n in outs if n not in ("solve_status", "solve_iterations")])
        by_maps.append(maps.interpolate(u[:3], u[3:]))
    assert len(got) >= 4 and np.allclose(got, exact, rtol=0, atol=EQ_MM), np.abs(np.subtract(got, exact)).max()
    e, m = output_errors(maps, got, exact), output_errors(maps, by_maps, exact)  # the maps' miss is far larger
    assert m["centre_mm"].max() > 100 * e["centre_mm"].max() and m["toe_deg"].max() > 100 * e["toe_deg"].max(), (e, m)
    _check_fmu(maps, fmu, tmp_path, model, 40, seed=2, pattern_bound=AXLE_COARSE_BOUND)


def test_own_corner_without_rack(tmp_path):
    """A right corner written here, no rack: the grid has its travel only; the FMU built from the
    maps read back from disk agrees with its solves."""
    model = model_from_text(OWN, str(tmp_path / "rear_sla.yaml"))
    maps = tabulate(model, grid_axes(model))
    assert [a.name for a in maps.axes] == ["wheel_travel_mm"]
    write_maps(maps, tmp_path / "maps")
    back = read_maps(tmp_path / "maps")
    assert np.array_equal(back.values, maps.values) and np.array_equal(back.slopes, maps.slopes)
    assert np.array_equal(back.compliance, maps.compliance)
    assert np.array_equal(back.loads.table, maps.loads.table) and back.loads.shape == (7,)
    fmu = build_fmu(back, tmp_path / "own.fmu")
    _check_fmu(back, fmu, tmp_path, model, 40, seed=3)
    # a right wheel: bump moves its centre outward (-Y) or inward consistently with dTrack's sign
    y = maps.interpolate([40.0])
    assert y[OUTPUTS.index("dTrack_mm")] == pytest.approx(-y[OUTPUTS.index("dY_mm")])


def test_bad_grid_options_and_maps_name_the_problem(tmp_path, capsys):
    assert main(["export-maps", "--model", "double_wishbone.yaml", "--out", str(tmp_path / "m"),
                 "--travel-nodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "--travel-nodes" in err and "found 1" in err
    assert main(["export-maps", "--model", "double_wishbone.yaml", "--out", str(tmp_path / "m"),
                 "--load-levels", "4"]) == 2
    err = capsys.readouterr().err
    assert "--load-levels" in err and "found 4" in err and "odd" in err
    assert main(["export-maps", "--model", "double_wishbone.yaml", "--out", str(tmp_path / "m"),
                 "--load-travel-nodes", "1"]) == 2
    assert "--load-travel-nodes" in capsys.readouterr().err
    assert main(["export-maps", "--model", "double_wishbone.yaml", "--out", str(tmp_path / "m"),
                 "--rack-mm", "10", "-10"]) == 2
    assert "--rack-mm" in capsys.readouterr().err
    model = model_from_text(OWN, "rear_sla.yaml")
    write_maps(tabulate(model, grid_axes(model, travel_nodes=3)), tmp_path / "maps")
    g = tmp_path / "maps" / "grid.json"
    data = json.loads(g.read_text())
    data["axes"][0]["values"] = [0.0, 0.0, 1.0]
    g.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=r"grid\.json.*axes\[0\]\.values.*increasing"):
        read_maps(tmp_path / "maps")
    assert main(["export-fmu", "--maps", str(tmp_path / "maps"), "--out", str(tmp_path / "x.fmu")]) == 2
    assert "axes[0].values" in capsys.readouterr().err
    assert main(["export-fmu", "--maps", str(tmp_path / "maps"), "--out", str(tmp_path / "x.fmu"),
                 "--start-with-maps"]) == 2
    assert "--start-with-maps goes with --model" in capsys.readouterr().err
    assert main(["export-fmu", "--model", "double_wishbone.yaml", "--out", str(tmp_path / "x.fmu"),
                 "--start-with-maps", "--no-equations"]) == 2
    assert "choose one" in capsys.readouterr().err and not (tmp_path / "x.fmu").exists()
    (tmp_path / "maps" / "slopes.csv").write_text("node\n0\n")
    data["axes"][0]["values"] = [-60.0, 0.0, 60.0]
    g.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=r"slopes\.csv.*rows"):
        read_maps(tmp_path / "maps")
    write_maps(tabulate(model, grid_axes(model, travel_nodes=3), load_axes=load_grid_axes(model, grid_axes(
        model, travel_nodes=3), 2), load_levels=3), tmp_path / "lt")
    g = tmp_path / "lt" / "grid.json"
    data = json.loads(g.read_text())
    data["load_tables"]["level_fractions"] = [-1.0, 0.0, 0.5, 1.0]
    g.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=r"load_tables\.level_fractions.*odd number"):
        read_maps(tmp_path / "lt")
    # maps of before the load tables (format /1, no load_tables) still read, without them
    data["format"] = "virtual_kc.kc_maps/1"
    del data["load_tables"]
    g.write_text(json.dumps(data))
    old = read_maps(tmp_path / "lt")
    assert old.loads is None and old.values.shape == (3, 15)
    with pytest.raises(ValueError, match="--load-levels: found 4"):
        tabulate(model, grid_axes(model, travel_nodes=3), load_levels=4)


def test_load_tables_hold_the_level_solves(corner):
    """The load channels' basis is the sequences' patterns (a force at the contact patch carries
    its moment about the wheel centre, 320 mm above); at a load-grid node and a level the maps
    return that level's full solve (to the solver's tolerance), and Hermite interpolation is
    exact for a cubic."""
    model, maps, _, _ = corner
    B = pattern_matrix(model, model.wheels[0])
    assert np.allclose(B[:, CHANNELS.index("Fx_cp_N")], [1, 0, 0, 0, -0.32, 0])
    assert np.allclose(B[:, CHANNELS.index("Fy_cp_N")], [0, 1, 0, 0.32, 0, 0])
    assert np.allclose(B[:, CHANNELS.index("Fx_hub_N")], [1, 0, 0, 0, 0, 0])
    lt = maps.loads
    assert lt.shape == (7, 7) and len(lt.fractions) == 5
    node = [a.values[i] for a, i in zip(lt.axes, (2, 5))]  # a load-grid node that is a maps node
    for c in ("Fx_cp_N", "Fy_cp_N", "Mz_Nm"):
        for f in (1.0, -0.5):
            u = B[:, CHANNELS.index(c)] * AMPLITUDES[CHANNELS.index(c)] * f
            exact, _ = solve_outputs(model, node, u)
            assert np.abs(maps.interpolate(node, u) - exact).max() < 1e-6, c
    x = np.array([-2.0, -0.5, 1.0, 3.0])
    cubic = (lambda t: 0.3 * t ** 3 - t ** 2 + 2 * t - 1, lambda t: 0.9 * t ** 2 - 2 * t + 2)
    for t in (-1.7, 0.2, 2.9):
        assert hermite(x, cubic[0](x), cubic[1](x), t) == pytest.approx(cubic[0](t), abs=1e-12)
    assert hermite(x, cubic[0](x), cubic[1](x), 4.0) == pytest.approx(cubic[0](3.0) + cubic[1](3.0))  # tangent beyond


def test_combined_loads_through_the_cross_tables(corner):
    """Every bundled pattern at once (braking, traction, lateral, wheel load, aligning torque, each
    uniform in +-its amplitude): the channels interact (braking winds the upright up, and the
    other loads act on another geometry), and the cross tables hold that to first order in the
    other channels. At a quarter of the amplitudes the maps meet the targets, and superposing
    the channels alone (no cross tables) misses toe by more than twice the target; at full
    amplitude the cross tables cut the superposition's error four- to sevenfold (docs/fmu.md:
    300 states, 1.2 mm, 0.23 deg, 0.07 deg against 6.0 mm, 2.7 deg, 1.2 deg) and stay within
    the bound measured there."""
    model, maps, _, _ = corner
    superposed = replace(maps, loads=replace(maps.loads, cross=None))
    for fraction, seed in ((0.25, 12), (1.0, 11)):
        pts, loads = pattern_states(maps, 16, SEQUENCE_CHANNELS, seed=seed, fraction=fraction)
        exact = [solve_outputs(model, p, ld)[0] for p, ld in zip(pts, loads)]
        tab = output_errors(maps, [maps.interpolate(p, ld) for p, ld in zip(pts, loads)], exact)
        sup = output_errors(maps, [superposed.interpolate(p, ld) for p, ld in zip(pts, loads)], exact)
        if fraction < 1.0:
            assert tab["centre_mm"].max() <= CENTRE_MM, tab["centre_mm"].max()
            assert tab["toe_deg"].max() <= TOE_CAMBER_DEG and tab["camber_deg"].max() <= TOE_CAMBER_DEG, tab
            assert sup["toe_deg"].max() > 2 * TOE_CAMBER_DEG, sup["toe_deg"].max()
        else:
            for k, bound in zip(("centre_mm", "toe_deg", "camber_deg"), COMBINED_FULL):
                assert tab[k].max() < bound, (k, tab[k].max())
                assert tab[k].max() * 4 < sup[k].max(), (k, tab[k].max(), sup[k].max())

def _cubic(points, rack_cubic=True):
    """A function cubic in travel times one cubic (``rack_cubic``) or linear in rack: what the
    interpolation reproduces exactly (the node values cubic along both, the slopes and the load
    remainders along the travel)."""
    t, r = np.asarray(points, float).T
    rack = 1.0 - 0.03 * r + (1e-3 * r ** 2 - 3e-5 * r ** 3 if rack_cubic else 0.0)
    return (1.0 + 0.02 * t - 3e-4 * t ** 2 + 4e-6 * t ** 3) * rack


def test_interpolation_is_exact_for_a_cubic_in_travel(corner, tmp_path):
    """Node values cubic in travel and rack (a product of cubics), slopes and load remainders cubic
    in travel and linear in rack: the maps' interpolation (Python reference) and the FMU (C) return
    them exactly between the nodes; the multilinear interpolation does not. The spline operator
    gives a cubic's derivative at the nodes exactly."""
    model, maps, _, _ = corner
    x = maps.axes[0].values
    S = spline_operator(x)
    assert np.allclose(S @ (x ** 3 - 2 * x), 3 * x ** 2 - 2, rtol=0, atol=1e-9)
    g, g1 = _cubic(maps.nodes()), _cubic(maps.nodes(), False)
    v0, v1 = maps.values[100], maps.values[40]
    values = g[:, None] * v0 + (1.0 - g[:, None]) * v1
    slopes = g1[:, None, None] * maps.slopes[100]
    lt = maps.loads
    gl = _cubic(np.stack([m.ravel() for m in np.meshgrid(*[a.values for a in lt.axes], indexing="ij")], axis=1), False)
    table = gl[:, None, None, None, None, None] * lt.table[10]
    synth = replace(maps, values=values, slopes=slopes, loads=replace(lt, table=table))
    flat = replace(synth, loads=replace(lt, table=np.broadcast_to(lt.table[10], lt.table.shape).copy()))
    fmu = build_fmu(synth, tmp_path / "cubic.fmu")
    slave = Slave(fmu, tmp_path)
    keep = [i for i in range(len(OUTPUTS)) if not OUTPUTS[i].startswith("q_")]  # the quaternion is normalised
    try:
        rng = np.random.default_rng(4)
        worst_linear = 0.0
        for p in rng.uniform([-60.0, -30.0], [60.0, 30.0], (12, 2)):
            u = pattern_matrix(model, model.wheels[0])[:, CHANNELS.index("Fx_cp_N")] * rng.uniform(-6000.0, 6000.0)
            gp, gp1 = _cubic([p])[0], _cubic([p], False)[0]
            want = gp * v0 + (1.0 - gp) * v1 + gp1 * maps.slopes[100] @ u
            want = want + gp1 * flat.loads.remainders(p, u)[0]  # the remainder at a constant table, scaled
            got = synth.interpolate(p, u)
            assert np.allclose(got[keep], want[keep], rtol=0, atol=1e-9), np.abs(got - want)[keep].max()
            assert np.allclose(slave.step(np.concatenate([p, u])), got, rtol=0, atol=1e-9)
            worst_linear = max(worst_linear, np.abs(synth.interpolate(p, u, cubic=False) - want)[keep].max())
        assert worst_linear > 1e-3
    finally:
        slave.close()


def test_spline_derivatives_match_finite_differences_of_solves(corner):
    """The derivatives the interpolation uses (the spline's, :mod:`virtual_kc.maps.hermite`) of the
    node values and of the slopes along travel and rack match central differences of the library's
    full solves (+-0.25 mm) at an inner node and at two corners of the grid."""
    model, maps, _, _ = corner
    no = len(OUTPUTS)
    for idx in ((6, 6), (0, 12), (12, 0)):
        n = int(np.ravel_multi_index(idx, maps.shape))
        p = maps.nodes()[n]
        for mask, ax in ((1, 0), (2, 1)):
            ys, Ds = [], []
            for sg in (1.0, -1.0):
                q = p.copy()
                q[ax] += sg * 0.25
                y, res = solve_outputs(model, q)
                ys.append(y)
                Ds.append(held_slopes(model, res).ravel())
            fd, fd_d = (ys[0] - ys[1]) / 0.5, (Ds[0] - Ds[1]) / 0.5
            spline = maps.derivatives[mask][n]
            assert np.abs(fd).max() > 0.4 and np.abs(fd_d).max() > 1e-5  # travel and rack move the wheel
            assert np.abs(spline[:no] - fd).max() < 5e-4 * np.abs(fd).max(), (idx, ax, np.abs(spline[:no] - fd).max())
            assert np.abs(spline[no:] - fd_d).max() < 1e-2 * np.abs(fd_d).max(), (idx, ax)


def test_braking_at_the_rebound_full_rack_corner_needs_the_cubic_terms(corner):
    """Where the loaded response bends most along the travels (rebound, full rack, 5-6 kN of
    braking), the default grid meets the targets with the cubic interpolation and misses toe
    without it (multilinear: up to 0.04 deg)."""
    model, maps, _, _ = corner
    B = pattern_matrix(model, model.wheels[0])[:, CHANNELS.index("Fx_cp_N")]
    pts = [(-53.7, -27.0), (-51.9, -27.0), (-54.5, -30.0), (-48.5, -30.0)]
    u = [B * -6000.0] * len(pts)
    exact = [solve_outputs(model, p, ld)[0] for p, ld in zip(pts, u)]
    cub = output_errors(maps, [maps.interpolate(p, ld) for p, ld in zip(pts, u)], exact)
    lin = output_errors(maps, [maps.interpolate(p, ld, cubic=False) for p, ld in zip(pts, u)], exact)
    assert cub["toe_deg"].max() <= TOE_CAMBER_DEG and cub["camber_deg"].max() <= TOE_CAMBER_DEG
    assert cub["centre_mm"].max() <= CENTRE_MM
    assert lin["toe_deg"].max() > 2 * TOE_CAMBER_DEG, lin["toe_deg"]


OWN_AXLE = """\
name: rear_sla_axle
description: The right rear corner of this file twice (the left one mirrored) with a rear anti-roll bar, for the coupling test.
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  rear_left:  {file: rear_sla.yaml, mirror: true, suffix: _L}
  rear_right: {file: rear_sla.yaml, suffix: _R}
hardpoints:
  bar_pivot_L: [-350, 330, 300]
  bar_pivot_R: [-350, -330, 300]
  bar_arm_L:   [-100, 560, 310]
  bar_arm_R:   [-100, -560, 310]
  bar_link_L:  [-100, 560, 200]
  bar_link_R:  [-100, -560, 200]
anti_roll_bars:
  rear_bar:
    pivots: [bar_pivot_L, bar_pivot_R]
    arm_ends: [bar_arm_L, bar_arm_R]
    drop_links:
      - {to: bar_link_L, body: bottom_link_L}
      - {to: bar_link_R, body: bottom_link_R}
    rate_Nm_per_deg: 25
"""


def test_own_axle_coupling_holds_both_wheels_loaded(tmp_path):
    """An axle written here (the corner above twice, a rear anti-roll bar, no rack): braking, or
    pushing sideways, both wheels at once is not the sum of each wheel alone (the bar carries
    both), and the coupling tables hold it. At the load-grid nodes, where only the loads are
    interpolated, with both wheels loaded on the same channel at random levels, the maps with the
    coupling meet the targets and miss by at least three times less than without it; the FMU is
    the Python reference there, and its maps read back from disk are the same."""
    (tmp_path / "rear_sla.yaml").write_text(OWN)
    model = model_from_text(OWN_AXLE, str(tmp_path / "rear_sla_axle.yaml"))
    assert [w.name for w in model.wheels] == ["rear_left", "rear_right"]
    axes = grid_axes(model, travel_nodes=5)
    maps = tabulate(model, axes, load_axes=load_grid_axes(model, axes, 3))
    lt = maps.loads
    assert lt.coupling.shape == (9, 2, 1, len(OUTPUTS), 6, 5) and lt.psi.shape == (9, 2, 1, 6, 2, 5)
    write_maps(maps, tmp_path / "maps")
    back = read_maps(tmp_path / "maps")
    assert np.array_equal(back.loads.coupling, lt.coupling) and np.array_equal(back.loads.psi, lt.psi)
    uncoupled = replace(maps, loads=replace(lt, coupling=None, psi=None))
    rng = np.random.default_rng(5)
    nodes = [[a.values[i] for a in lt.axes] for i in (0, 1, 2)]  # the diagonal of the 3 x 3 load grid
    fmu = build_fmu(back, tmp_path / "own_axle.fmu")
    assert validate_fmu(str(fmu)) == []
    slave = Slave(fmu, tmp_path)
    try:
        for c in ("Fx_cp_N", "Fy_cp_N"):
            i = CHANNELS.index(c)
            got, plain, exact = [], [], []
            for s in range(8):
                point = nodes[s % 3]
                a = rng.uniform(0.4, 1.0, 2) * AMPLITUDES[i] * rng.choice([-1.0, 1.0], 2)
                u = np.concatenate([lt.patterns[0][:, i] * a[0], lt.patterns[1][:, i] * a[1]])
                exact.append(solve_outputs(model, point, u)[0])
                got.append(maps.interpolate(point, u))
                plain.append(uncoupled.interpolate(point, u))
                assert np.allclose(slave.step(np.concatenate([point, u])), got[-1], rtol=0, atol=1e-9)
            e, e0 = output_errors(maps, got, exact), output_errors(maps, plain, exact)
            assert e["centre_mm"].max() <= CENTRE_MM and e["toe_deg"].max() <= TOE_CAMBER_DEG, (c, e)
            assert e["camber_deg"].max() <= TOE_CAMBER_DEG, (c, e)
            for k in ("centre_mm", "toe_deg", "camber_deg"):
                assert e[k].max() * 3 < e0[k].max(), (c, k, e[k].max(), e0[k].max())
    finally:
        slave.close()
    # maps of format /3 name a missing table; maps of before (format /2: no cross tables, no
    # coupling) still read, without them, and build an FMU that is their reference
    (tmp_path / "maps" / "load_cross.csv").rename(tmp_path / "cross.csv")
    with pytest.raises(ConfigError, match=r"load_cross\.csv"):
        read_maps(tmp_path / "maps")
    (tmp_path / "maps" / "load_coupling.csv").unlink()
    g = tmp_path / "maps" / "grid.json"
    g.write_text(g.read_text().replace("virtual_kc.kc_maps/3", "virtual_kc.kc_maps/2"))
    old = read_maps(tmp_path / "maps")
    assert old.loads.cross is None and old.loads.coupling is None
    assert np.array_equal(old.loads.table, lt.table)
    fmu2 = build_fmu(old, tmp_path / "format2.fmu")
    slave = Slave(fmu2, tmp_path / "f2")
    try:
        u = np.concatenate([lt.patterns[0] @ [900.0, 300.0, -700.0, 400.0, 60.0, 20.0], lt.patterns[1][:, 0] * -2500.0])
        assert np.allclose(slave.step(np.concatenate([nodes[1], u])), old.interpolate(nodes[1], u), rtol=0, atol=1e-9)
    finally:
        slave.close()


# -- the model's equations in the FMU (kc_solve.h, docs/fmu.md "The model's equations") --------------
EQ_MM, EQ_DEG = 1e-4, 1e-5  # the FMU's solve against the library's: its tolerance (1e-3 N, 1 N*mm) is looser


def _equations_agree(model, maps, slave, pts, loads, least: int):
    """Step the FMU (use_model_equations on) through the states; where the library's solve converges
    the FMU's answer is the library's to EQ_MM / EQ_DEG and the step says it solved them."""
    checked = 0
    for p, ld in zip(pts, loads):
        y = slave.step(np.concatenate([p, ld]))
        assert slave.status()[0] == 1, (p, ld)
        try:
            exact = solve_outputs(model, p, ld)[0]
        except ValueError:  # the library's own solve does not converge there
            continue
        e = output_errors(maps, [y], [exact])
        assert e["centre_mm"].max() <= EQ_MM and e["toe_deg"].max() <= EQ_DEG, (p, ld, e)
        assert e["camber_deg"].max() <= EQ_DEG and e["swa_deg"].max() <= EQ_DEG, (p, ld, e)
        assert np.allclose(y, exact, rtol=0, atol=EQ_MM), np.abs(y - exact).max()
        checked += 1
    assert checked >= least, checked


def test_own_corner_equations_meet_any_combination_of_loads(tmp_path, capfd):
    """The right corner written here, its equations in the FMU: fmpy validates it; by default
    (use_model_equations true) every wrench component at once at the bundled sequences' full
    amplitudes (where the maps miss by millimetres) is the library's solve; with the parameter
    false (or the FMU built to start so) it is the maps' FMU; a step its equations cannot solve
    gives the maps' answer, says so (status -1, fmi2Warning) and the next step solves again."""
    model = model_from_text(OWN, str(tmp_path / "rear_sla.yaml"))
    maps = tabulate(model, grid_axes(model, travel_nodes=5), load_levels=0)
    fmu = build_fmu(maps, tmp_path / "own_eq.fmu", model=model)
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    extra = {v.name: (v.type, v.causality, v.start) for v in md.modelVariables if v.type != "Real"}
    assert extra == {"use_model_equations": ("Boolean", "parameter", "true"),
                     "solve_status": ("Integer", "output", None), "solve_iterations": ("Integer", "output", None)}
    pts, loads = random_states(maps, 14, 1.0, seed=11)
    off = build_fmu(maps, tmp_path / "own_maps_first.fmu", model=model, equations_start=False)
    assert validate_fmu(str(off)) == []
    assert [v.start for v in fmpy.read_model_description(str(off)).modelVariables
            if v.name == "use_model_equations"] == ["false"]
    assert fmpy.read_model_description(str(off)).guid != md.guid
    for f, equations in ((off, None), (fmu, False)):  # the maps: started so, or switched off
        first = Slave(f, tmp_path / f.stem, equations=equations)
        try:
            assert np.allclose(first.step(np.concatenate([pts[0], loads[0]])), maps.interpolate(pts[0], loads[0]),
                               rtol=0, atol=1e-9)
            assert first.status() == (0, 0)
        finally:
            first.close()
    slave = Slave(fmu, tmp_path)  # as built: the equations
    try:
        _equations_agree(model, maps, slave, pts, loads, least=10)
        assert slave.status()[1] > 0
        p2, l2 = pattern_states(replace(maps, loads=tabulate(model, grid_axes(model, travel_nodes=3)).loads),
                                6, SEQUENCE_CHANNELS, seed=12)
        _equations_agree(model, maps, slave, p2, l2, least=5)
        # an input no equilibrium answers: the maps' values, status -1, a warning, not an error
        bad = np.concatenate([pts[1], [0.0, 0.0, 1e12, 0.0, 0.0, 0.0]])
        slave.s.setReal([v.valueReference for v in slave.inputs], [float(x) for x in bad])
        capfd.readouterr()
        slave.s.doStep(slave.t, 0.001)  # fmi2Warning: fmpy logs it and goes on
        assert "equations did not converge" in "".join(capfd.readouterr())
        y = np.array(slave.s.getReal([v.valueReference for v in slave.outputs]))
        assert slave.status()[0] == -1 and np.allclose(y, maps.interpolate(bad[:1], bad[1:]), rtol=1e-12, atol=1e-9)
        _equations_agree(model, maps, slave, pts[2:5], loads[2:5], least=2)
    finally:
        slave.close()


def test_own_axle_equations_and_what_cannot_go_in(tmp_path, capsys):
    """The axle written here (anti-roll bar, no rack): with its equations the FMU answers every
    wrench component of both wheels at once at full amplitude as the library's solve does. A model
    with friction elements (a history the FMU does not have) is refused by build_fmu, and
    export-fmu builds its FMU from the maps alone and says why."""
    (tmp_path / "rear_sla.yaml").write_text(OWN)
    model = model_from_text(OWN_AXLE, str(tmp_path / "rear_sla_axle.yaml"))
    maps = tabulate(model, grid_axes(model, travel_nodes=3), load_levels=0)
    fmu = build_fmu(maps, tmp_path / "own_axle_eq.fmu", model=model)
    assert validate_fmu(str(fmu)) == []
    slave = Slave(fmu, tmp_path)  # as built: the equations
    try:
        pts, loads = random_states(maps, 6, 1.0, seed=13)
        _equations_agree(model, maps, slave, pts, loads, least=4)
    finally:
        slave.close()
    friction = load_model("double_wishbone_friction.yaml")
    fmaps = tabulate(friction, grid_axes(friction, travel_nodes=3, rack_nodes=3), load_levels=0)
    with pytest.raises(ValueError, match="friction elements"):
        build_fmu(fmaps, tmp_path / "f.fmu", model=friction)
    assert main(["export-fmu", "--model", "double_wishbone_friction.yaml", "--out", str(tmp_path / "g.fmu"),
                 "--travel-nodes", "3", "--rack-nodes", "3", "--load-levels", "0", "--start-with-maps"]) == 0
    out = capsys.readouterr().out
    assert "without the model's equations (it has friction elements" in out
    assert "--start-with-maps has nothing to switch" in out
    names = {v.name for v in fmpy.read_model_description(str(tmp_path / "g.fmu")).modelVariables}
    assert "use_model_equations" not in names


@pytest.mark.parametrize("name", ["double_wishbone.yaml", "double_wishbone_axle.yaml", "multilink_5link_axle.yaml",
                                  "double_wishbone_axle_steering.yaml", "twist_beam_axle.yaml"])
def test_sparse_pattern_holds_the_jacobian(name):
    """The FMU factorises the Jacobian over the pattern equations.sparse_lu_pattern derives from the
    model's elements (no pivoting, its fill included): every entry the library's exact Jacobian has
    at random states lies inside it, and the order's factors solve as the dense solve does; the
    compressed storage kc_solve.h factorises in (equations.compact_lu_layout) holds those factors,
    its updates reaching the entries the dense array's do, bit for bit."""
    from virtual_kc.maps.equations import compact_lu_layout, sparse_lu_pattern
    from virtual_kc.solver import kernel
    model = load_model(name)
    order, starts, rows, flops = sparse_lu_pattern(model.layout)
    n = model.n_unknowns
    assert sorted(order) == list(range(n)) and flops < (2 * n ** 3) // 3 // 10
    pos = np.empty(n, int)
    pos[order] = np.arange(n)
    inside = np.eye(n, dtype=bool)
    for k, p in enumerate(order):
        r = rows[starts[k]: starts[k + 1]]
        assert np.all(pos[r] > k)
        inside[r, p] = inside[p, r] = True
    nw = len(model.wheels)
    rng = np.random.default_rng(4)
    axes = grid_axes(model, travel_nodes=3, rack_nodes=3)
    for _ in range(3):
        p = [rng.uniform(a.values[0], a.values[-1]) for a in axes]
        out, res = solve_outputs(model, p, rng.uniform(-0.3, 0.3, (nw, 6)) * [4000, 3000, 3000, 500, 500, 100])
        x = np.asarray(res.x) + rng.normal(0.0, 1e-3, n)
        J = kernel.jacobian(model, x, res.action)[1]
        assert not np.any((J != 0.0) & ~inside), np.argwhere((J != 0.0) & ~inside)[:5]
        # LU in that order, no pivoting, over the pattern: the dense solve's answer
        A = J.copy()
        for k, p in enumerate(order):
            r = rows[starts[k]: starts[k + 1]]
            A[r, p] /= A[p, p]
            A[np.ix_(r, r)] -= np.outer(A[r, p], A[p, r])
        b = rng.normal(size=n)
        y = b.copy()
        for k, p in enumerate(order):
            r = rows[starts[k]: starts[k + 1]]
            y[r] -= A[r, p] * y[p]
        for k in range(n - 1, -1, -1):
            p = order[k]
            r = rows[starts[k]: starts[k + 1]]
            y[p] = (y[p] - A[p, r] @ y[r]) / A[p, p]
        assert np.allclose(y, np.linalg.solve(J, b), rtol=1e-8, atol=1e-12 * np.abs(np.linalg.solve(J, b)).max())
        # the same factorisation in the compressed storage: the same entries, the same values
        gather, ustart, upd = compact_lu_layout(order, starts, rows)
        assert len(gather) == n + 2 * starts[-1] and len(set(gather.tolist())) == len(gather)
        V = J.ravel()[gather].copy()
        for k in range(n):
            nk, v0 = starts[k + 1] - starts[k], k + 2 * starts[k]
            V[v0 + 1 + nk: v0 + 1 + 2 * nk] /= V[v0]
            V[upd[ustart[k]: ustart[k + 1]]] -= np.outer(V[v0 + 1 + nk: v0 + 1 + 2 * nk], V[v0 + 1: v0 + 1 + nk]).ravel()
        assert np.array_equal(V, A.ravel()[gather])


JACOBIAN_PROBE = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "kc_probe.h"
#include "kc_solve.h"
/* reads the inputs u and a state x; writes f and the Jacobian at x (kc_jacobian, every entry; the
   angles' sines and cosines from anchors near x, as in a Newton iteration), then the Jacobian's
   entries the sparse factorisation reads (its pattern) */
int main(void) {
    static kc_solver S;
    static double x[KC_NX], J[KC_NX * KC_NX];
    double u[KC_N_INPUTS];
    int i;
    for (i = 0; i < KC_N_INPUTS; i++) if (scanf("%lf", &u[i]) != 1) return 2;
    for (i = 0; i < KC_NX; i++) if (scanf("%lf", &x[i]) != 1) return 2;
    kc_solver_reset(&S);
    kc_action_of(u, S.act);
    for (i = 0; i < KC_NX; i++) J[i] = x[i] + (i < 6 * KC_NE && i % 6 >= 3 ? 0.004 : 0.0);
    kc_residual(&S, J, S.f);  /* the angles' sines and cosines anchored 0.004 rad away (kc_sincos_near) */
    kc_jacobian(&S, x, J, 1);
    for (i = 0; i < KC_NX; i++) printf("%.17g\n", S.f[i]);
    for (i = 0; i < KC_NX * KC_NX; i++) printf("%.17g\n", J[i]);
    for (i = 0; i < KC_NX * KC_NX; i++) J[i] = NAN;
    kc_jacobian(&S, x, J, 0);
    for (i = 0; i < KC_NX * KC_NX; i++) printf("%.17g\n", J[i]);
    return 0;
}
"""


@pytest.mark.parametrize("name", ["own", "double_wishbone_axle.yaml", "multilink_5link_axle.yaml",
                                  "double_wishbone_axle_steering.yaml", "twist_beam_axle.yaml"])
def test_fmu_equations_tangent_is_the_librarys(name, tmp_path):
    """The Jacobian the FMU's Newton steps factorise (kc_solve.h's kc_jacobian, compiled from the
    header export-fmu writes) is the library's exact Jacobian (kernel.jacobian: closed form and
    complex step), entry for entry, at loaded states off equilibrium; its residual is the
    library's; the entries the sparse factorisation reads are those of the whole Jacobian. A wrong
    tangent would not show in the FMU's answers (Newton's test is the residual), only in its
    cost: this is where it shows."""
    import subprocess
    from virtual_kc.maps.equations import equations_header
    from virtual_kc.maps.fmu import SOLVER, c_array, compiler
    from virtual_kc.solver import kernel
    from virtual_kc.solver.loads import to_action
    from virtual_kc.maps.maps import loaded_case
    if name == "own":
        model = model_from_text(OWN, str(tmp_path / "rear_sla.yaml"))
    else:
        model = load_model(name)
    axes = grid_axes(model, travel_nodes=3, rack_nodes=3)
    nw, n_ax, n = len(model.wheels), len(axes), model.n_unknowns
    header = (f"#define KC_N_INPUTS {n_ax + 6 * nw}\n#define KC_N_WHEELS {nw}\n#define KC_OUTPUTS_PER_WHEEL {len(OUTPUTS)}\n"
              + c_array("KC_INPUT_START", "double", np.zeros(n_ax + 6 * nw)) + equations_header(model, axes, c_array))
    (tmp_path / "kc_probe.h").write_text(header)
    (tmp_path / "kc_solve.h").write_bytes(SOLVER.read_bytes())
    (tmp_path / "probe.c").write_text(JACOBIAN_PROBE)
    subprocess.run([compiler(), "-O2", "-std=c99", "-o", str(tmp_path / "probe"), str(tmp_path / "probe.c"), "-lm"],
                   check=True, capture_output=True)
    rng = np.random.default_rng(21)
    amp = np.array([4000.0, 3000.0, 3000.0, 5e5, 5e5, 1e5])  # N, N*mm: the wheel-centre wrench
    for _ in range(3):
        p = np.array([rng.uniform(a.values[0], a.values[-1]) for a in axes])
        loads = rng.uniform(-0.5, 0.5, (nw, 6)) * amp
        _, res = solve_outputs(model, p)  # a state near the travel's: off equilibrium, every term of the tangent at work
        x = np.asarray(res.x) + rng.normal(0.0, 1e-2, n)
        u = np.concatenate([p, loads.ravel()])
        out = subprocess.run([str(tmp_path / "probe")], input=" ".join(repr(float(v)) for v in np.concatenate([u, x])),
                             capture_output=True, text=True, check=True).stdout.split()
        vals = np.array([float(v) for v in out])
        f_c, J_c, Jp_c = vals[:n], vals[n: n + n * n].reshape(n, n), vals[n + n * n:].reshape(n, n)
        f_lib, J_lib = kernel.jacobian(model, x, to_action(model, loaded_case(model, p, loads)))
        scale = np.abs(J_lib).max(axis=1, keepdims=True)  # each row's size: moments in N*mm, forces in N
        assert np.allclose(f_c, f_lib, rtol=1e-9, atol=1e-9 * np.abs(f_lib).max())
        assert np.all(np.abs(J_c - J_lib) <= 1e-12 * scale), np.unravel_index(np.argmax(np.abs(J_c - J_lib) / scale), J_c.shape)
        seen = ~np.isnan(Jp_c)
        assert np.array_equal(Jp_c[seen], J_c[seen]) and np.all(J_c[~seen] == 0.0)
