"""RerunSink: writes a verifiable .rrd whose logged geometry reads back exactly.

Uses a local StepRecord stand-in with exactly the docs/CONTRACT.md fields (the core's StepRecord
is not imported). Only ``mode="file"`` (and a serve smoke test) can run here: no viewer.
"""
from __future__ import annotations

import math
import shutil
import socket
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from virtual_kc.sinks.rerun_sink import (  # noqa: E402
    EXACT_POSITIONS_COMPONENT,
    MAIN_CHANNELS,
    DesignGeometry,
    RerunSink,
    read_rrd_points,
)

# Any misuse of the Rerun API inside the sink (which Rerun only warns about) fails the test.
pytestmark = pytest.mark.filterwarnings("error::rerun.error_utils.RerunWarning")

N_STEPS = 5
EXAGGERATE = 20.0
TOL_M = 1e-9


# --------------------------------------------------------------------------- stand-in records

@dataclass(frozen=True)
class BushingState:
    position_mm: np.ndarray
    force_local_N: np.ndarray
    moment_local_Nmm: np.ndarray
    rotation: np.ndarray
    deformation_local: np.ndarray


@dataclass(frozen=True)
class SpringRodState:
    axial_force_N: float
    axial_deformation_mm: float
    end1_mm: np.ndarray
    end2_mm: np.ndarray


@dataclass(frozen=True)
class StepRecord:
    index: int
    label: str
    phase: str
    inputs: dict
    channels: dict
    converged: bool
    iterations: int
    substeps: int
    residual_N: float
    residual_Nmm: float
    solve_ms: float
    message: str
    wheel_centre_mm: np.ndarray
    wheel_rotation: np.ndarray
    load_point_mm: np.ndarray
    load_force_N: np.ndarray
    load_moment_Nmm: np.ndarray
    bushings: dict
    spring_rods: dict
    hardpoints_mm: dict
    compliance_6x6: np.ndarray | None


HARDPOINTS = {
    "lca/front": (200.0, 350.0, 150.0),
    "lca/rear": (-200.0, 360.0, 160.0),
    "lca/outer": (0.0, 720.0, 120.0),
    "uca/front": (120.0, 450.0, 480.0),
    "uca/rear": (-150.0, 460.0, 490.0),
    "uca/outer": (10.0, 680.0, 520.0),
    "knuckle/wheel_centre": (0.0, 780.0, 300.0),
    "knuckle/tie_rod_outer": (-140.0, 700.0, 250.0),
    "rack/tie_rod_inner": (-150.0, 320.0, 240.0),
    "damper/top": (-20.0, 560.0, 750.0),
    "damper/bottom": (-10.0, 640.0, 200.0),
}
LINKS = [
    ("lca", ["lca/front", "lca/outer", "lca/rear"]),
    ("uca", ["uca/front", "uca/outer", "uca/rear"]),
    ("knuckle", ["lca/outer", "knuckle/tie_rod_outer", "uca/outer", "knuckle/wheel_centre",
                 "lca/outer"]),
    ("tie_rod", ["rack/tie_rod_inner", "knuckle/tie_rod_outer"]),
    ("spring", ["damper/bottom", "damper/top"]),
]
BUSHINGS = ["lca/front", "lca/rear"]
GROUND = {"lca/front", "lca/rear", "uca/front", "uca/rear", "rack/tie_rod_inner", "damper/top"}


def make_design() -> DesignGeometry:
    return DesignGeometry(
        hardpoints_mm={k: np.array(v) for k, v in HARDPOINTS.items()},
        links=LINKS,
        wheel_centre_key="knuckle/wheel_centre",
        wheel_radius_mm=320.0,
        wheel_width_mm=200.0,
        spring_rods=["spring"],
        bushings=BUSHINGS,
    )


def make_step(i: int) -> StepRecord:
    """Deterministic, irrational-looking deflections (tenths of a mm, hundredths of a degree)."""
    rng = np.random.default_rng(1000 + i)
    hps = {}
    for k, v in HARDPOINTS.items():
        scale = 0.05 if k in GROUND else 0.8  # bushing-mounted points move a little
        hps[k] = np.array(v) + scale * (i + 1) * rng.standard_normal(3)
    camber = math.radians(0.013 * (i + 1))
    toe = math.radians(-0.007 * (i + 1))
    rot = Rotation.from_euler("xz", [camber, toe]).as_matrix()
    bushings = {}
    for j, name in enumerate(BUSHINGS):
        brot = Rotation.from_euler("z", 0.3 + 0.2 * j).as_matrix()
        bushings[name] = BushingState(
            position_mm=hps[name].copy(),
            force_local_N=np.array([100.0 * (i + 1), -50.0 * (j + 1), 25.0 * i]),
            moment_local_Nmm=np.array([0.0, 1e3 * i, 0.0]),
            rotation=brot,
            deformation_local=np.zeros(6),
        )
    springs = {"spring": SpringRodState(
        axial_force_N=3000.0 + 10.0 * i, axial_deformation_mm=0.1 * i,
        end1_mm=hps["damper/bottom"].copy(), end2_mm=hps["damper/top"].copy())}
    wc = hps["knuckle/wheel_centre"]
    return StepRecord(
        index=i,
        label=f"sweep_up/{i:03d}",
        phase="sweep_up",
        inputs={"Fy_N": 500.0 * i, "rack_mm": 0.0},
        channels={
            "dX_mm": 0.1 * i, "dY_mm": -0.2 * i, "dZ_mm": 0.05 * i, "dCamber_deg": 0.013 * i,
            "dSWA_deg": 0.0, "dToe_deg": -0.007 * i, "dTrack_mm": 0.3 * i,
            "dWheelbase_mm": 0.0, "spring.force_N": 3000.0 + 10.0 * i,
        },
        converged=i != 3,
        iterations=4 + i,
        substeps=1,
        residual_N=1e-7 * (i + 1),
        residual_Nmm=1e-4,
        solve_ms=2.5,
        message="" if i != 3 else "line search stalled",
        wheel_centre_mm=wc.copy(),
        wheel_rotation=rot,
        load_point_mm=wc + np.array([0.0, 0.0, -300.0]),
        load_force_N=np.array([0.0, 500.0 * i, 0.0]),
        load_moment_Nmm=np.zeros(3),
        bushings=bushings,
        spring_rods=springs,
        hardpoints_mm=hps,
        compliance_6x6=None,
    )


# --------------------------------------------------------------------------- helpers

def rerun_cli() -> list[str]:
    exe = Path(sys.executable).with_name("rerun")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("rerun")
    return [found] if found else [sys.executable, "-m", "rerun_cli"]


def verify(path: Path) -> None:
    proc = subprocess.run([*rerun_cli(), "rrd", "verify", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"rerun rrd verify failed:\n{proc.stdout}\n{proc.stderr}"


def temporal_rows(path: Path, entity: str, component: str) -> dict[int, object]:
    """{step: value} for one component of one entity, checking there is one row per step."""
    steps: list[int] = []
    values: dict[int, object] = {}
    for chunk in RrdReader(path).stream().filter(content=entity, has_timeline="step").to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        for s, v in zip(batch.column("step").to_pylist(), batch.column(component).to_pylist()):
            steps.append(s)
            values[s] = v
    assert sorted(steps) == list(range(N_STEPS)), f"{entity} {component}: rows at steps {steps}"
    return values


@pytest.fixture(scope="module")
def steps() -> list[StepRecord]:
    return [make_step(i) for i in range(N_STEPS)]


@pytest.fixture(scope="module")
def rrd(tmp_path_factory, steps) -> Path:
    path = tmp_path_factory.mktemp("rerun") / "run.rrd"
    with RerunSink(mode="file", path=path, design=make_design(), exaggerate=EXAGGERATE,
                   recording_name="test run") as sink:
        for s in steps:
            sink.write(s)
    return path


# --------------------------------------------------------------------------- tests

def test_file_verifies(rrd):
    verify(rrd)


def test_entity_paths_and_one_row_per_step(rrd):
    chunks = RrdReader(rrd).stream().to_chunks()
    entities = {c.entity_path for c in chunks}
    expected_static = {"/suspension", "/notes", "/suspension/design/links",
                       "/suspension/design/hardpoints", "/suspension/design/wheel"}
    expected_temporal = {
        "/suspension/deformed/hardpoints", "/suspension/deformed/links",
        "/suspension/deformed/spring_rods", "/suspension/deformed/wheel",
        "/suspension/deformed/bushings", "/suspension/deformed/bushing_forces",
        "/suspension/deformed/load", "/suspension/true/hardpoints",
        "/suspension/true/wheel_centre", "/suspension/true/load_point", "/log",
        *(f"/channels/{c}" for c in MAIN_CHANNELS), "/channels/spring.force_N",
        "/channels/inputs/Fy_N", "/solver/residual_N", "/solver/converged",
    }
    assert expected_static | expected_temporal <= entities, sorted(
        (expected_static | expected_temporal) - entities)
    # Only the "step" timeline (log_time / log_tick are disabled).
    assert {t for c in chunks for t in c.timeline_names} == {"step"}
    static = {c.entity_path for c in chunks if c.is_static}
    assert expected_static <= static
    assert not (expected_temporal & static)
    temporal_rows(rrd, "/suspension/deformed/hardpoints", "Points3D:positions")
    temporal_rows(rrd, "/suspension/deformed/links", "LineStrips3D:strips")
    temporal_rows(rrd, "/suspension/deformed/wheel", "Cylinders3D:centers")
    temporal_rows(rrd, "/log", "TextLog:text")
    # The blueprint travels with the recording.
    assert RrdReader(rrd).blueprints()


def test_deformed_hardpoints_are_magnified(rrd, steps):
    design = make_design()
    keys = list(design.hardpoints_mm)
    got = read_rrd_points(rrd, "suspension/deformed/hardpoints")
    assert sorted(got) == list(range(N_STEPS))
    for s in steps:
        d = np.array([design.hardpoints_mm[k] for k in keys]) * 1e-3
        t = np.array([s.hardpoints_mm[k] for k in keys]) * 1e-3
        expected = d + EXAGGERATE * (t - d)
        # Points3D positions are float32 in Rerun: the logged value is expected, rounded once.
        np.testing.assert_allclose(got[s.index], expected.astype(np.float32), rtol=0, atol=TOL_M)
        assert np.max(np.abs(got[s.index] - expected)) < 1e-6  # float32 resolution at ~1 m
        # The magnification is visible: deflections of < 1 mm drawn 20x larger.
        assert np.max(np.abs(expected - t)) > 1e-3


def test_links_and_spring_rods_are_strips_of_the_drawn_hardpoints(rrd, steps):
    """Each step's links and spring rods (cut from the drawn hardpoints when a batch is sent)
    are the magnified hardpoints of each link, in its order, with its label."""
    design = make_design()
    strips = temporal_rows(rrd, "/suspension/deformed/links", "LineStrips3D:strips")
    labels = temporal_rows(rrd, "/suspension/deformed/links", "LineStrips3D:labels")
    rods = temporal_rows(rrd, "/suspension/deformed/spring_rods", "LineStrips3D:strips")
    links = [(n, keys) for n, keys in LINKS if n != "spring"]
    for s in steps:
        def drawn(k):
            d = design.hardpoints_mm[k] * 1e-3
            return d + EXAGGERATE * (s.hardpoints_mm[k] * 1e-3 - d)
        assert labels[s.index] == [n for n, _ in links]
        assert len(strips[s.index]) == len(links)
        for strip, (_, keys) in zip(strips[s.index], links):
            np.testing.assert_allclose(np.array(strip), np.array([drawn(k) for k in keys], dtype=np.float32),
                                       rtol=0, atol=TOL_M)
        (rod,) = rods[s.index]
        np.testing.assert_allclose(np.array(rod), np.array([drawn(k) for k in ("damper/bottom", "damper/top")],
                                                           dtype=np.float32), rtol=0, atol=TOL_M)


def test_true_hardpoints_exact(rrd, steps):
    keys = list(HARDPOINTS)
    exact = read_rrd_points(rrd, "suspension/true/hardpoints", component=EXACT_POSITIONS_COMPONENT)
    approx = read_rrd_points(rrd, "suspension/true/hardpoints")
    labels = temporal_rows(rrd, "/suspension/true/hardpoints", "Points3D:labels")
    for s in steps:
        t = np.array([s.hardpoints_mm[k] for k in keys]) * 1e-3
        assert labels[s.index] == keys
        np.testing.assert_allclose(exact[s.index], t, rtol=0, atol=TOL_M)
        np.testing.assert_allclose(approx[s.index], t.astype(np.float32), rtol=0, atol=TOL_M)
    wc = read_rrd_points(rrd, "suspension/true/wheel_centre", component=EXACT_POSITIONS_COMPONENT)
    for s in steps:
        np.testing.assert_allclose(wc[s.index][0], s.wheel_centre_mm * 1e-3, rtol=0, atol=TOL_M)


def test_wheel_pose_and_forces(rrd, steps):
    design = make_design()
    c0 = design.hardpoints_mm["knuckle/wheel_centre"] * 1e-3
    centres = temporal_rows(rrd, "/suspension/deformed/wheel", "Cylinders3D:centers")
    quats = temporal_rows(rrd, "/suspension/deformed/wheel", "Cylinders3D:quaternions")
    vectors = temporal_rows(rrd, "/suspension/deformed/bushing_forces", "Arrows3D:vectors")
    load = temporal_rows(rrd, "/suspension/deformed/load", "Arrows3D:vectors")
    for s in steps:
        expected_c = c0 + EXAGGERATE * (s.wheel_centre_mm * 1e-3 - c0)
        np.testing.assert_allclose(centres[s.index][0], expected_c.astype(np.float32), atol=TOL_M)
        # The cylinder axis (local +Z) is the carrier Y axis of the magnified wheel rotation.
        axis = Rotation.from_quat(quats[s.index][0]).apply([0.0, 0.0, 1.0])
        rotvec = Rotation.from_matrix(s.wheel_rotation).as_rotvec()
        expected_axis = Rotation.from_rotvec(EXAGGERATE * rotvec).as_matrix()[:, 1]
        np.testing.assert_allclose(axis, expected_axis, atol=1e-6)
        # Bushing reactions: global = rotation @ local, 0.1 mm/N = 1e-4 m/N.
        for j, name in enumerate(BUSHINGS):
            b = s.bushings[name]
            np.testing.assert_allclose(vectors[s.index][j], 1e-4 * (b.rotation @ b.force_local_N),
                                       rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(load[s.index][0], 1e-4 * s.load_force_N, rtol=1e-6, atol=1e-7)


def test_channels_and_log(rrd, steps):
    dx = temporal_rows(rrd, "/channels/dX_mm", "Scalars:scalars")
    fy = temporal_rows(rrd, "/channels/inputs/Fy_N", "Scalars:scalars")
    spring = temporal_rows(rrd, "/channels/spring.force_N", "Scalars:scalars")
    text = temporal_rows(rrd, "/log", "TextLog:text")
    level = temporal_rows(rrd, "/log", "TextLog:level")
    for s in steps:
        assert dx[s.index] == [s.channels["dX_mm"]]  # Scalars are float64: exact
        assert fy[s.index] == [s.inputs["Fy_N"]]
        assert spring[s.index] == [s.channels["spring.force_N"]]
        assert s.label in text[s.index][0]
        assert level[s.index] == (["WARN"] if not s.converged else ["INFO"])


def test_exception_inside_with_leaves_verifiable_file(tmp_path, steps):
    path = tmp_path / "crash.rrd"
    with pytest.raises(RuntimeError, match="solver exploded"):
        with RerunSink(mode="file", path=path, design=make_design()) as sink:
            sink.write(steps[0])
            sink.write(steps[1])
            raise RuntimeError("solver exploded")
    assert not sink.is_open
    verify(path)
    assert sorted(read_rrd_points(path, "suspension/true/hardpoints")) == [0, 1]
    sink.close()  # idempotent


def test_lifecycle_and_validation(tmp_path, steps):
    sink = RerunSink(mode="file", path=tmp_path / "x.rrd", design=make_design())
    with pytest.raises(RuntimeError):
        sink.write(steps[0])
    sink.open()
    sink.write(steps[0])
    sink.close()
    sink.close()
    with pytest.raises(RuntimeError):
        sink.write(steps[1])
    verify(tmp_path / "x.rrd")

    with pytest.raises(ValueError):
        RerunSink(mode="file", design=make_design())  # no path
    with pytest.raises(ValueError):
        RerunSink(mode="bogus", path=tmp_path / "y.rrd", design=make_design())
    with pytest.raises(ValueError):
        RerunSink(mode="file", path=tmp_path / "y.rrd", design=make_design(), exaggerate=0.0)
    with pytest.raises(ValueError, match="unknown hardpoints"):
        DesignGeometry(hardpoints_mm={"a/p": np.zeros(3)}, links=[("l", ["a/p", "b/q"])],
                       wheel_centre_key="a/p")
    with pytest.raises(ValueError, match="not link names"):
        DesignGeometry(hardpoints_mm={"a/p": np.zeros(3)}, links=[], wheel_centre_key="a/p",
                       spring_rods=["nope"])


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_mode_opens_and_closes(steps):
    sink = RerunSink(mode="serve", serve_port=_free_port(), design=make_design())
    with sink:
        assert sink.url is not None and sink.url.startswith("rerun+http://")
        sink.write(steps[0])
    assert not sink.is_open


def _all_rows(path: Path) -> dict:
    """{(entity, component, step): value} of every temporal row in a .rrd."""
    out = {}
    for chunk in RrdReader(path).stream().filter(has_timeline="step").to_chunks():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name == "step" or name.startswith("rerun."):
                continue
            for s, v in zip(batch.column("step").to_pylist(), batch.column(name).to_pylist()):
                if v is not None:
                    assert (chunk.entity_path, name, s) not in out
                    out[(chunk.entity_path, name, s)] = v
    return out


def test_batching_does_not_change_what_is_recorded(tmp_path, steps):
    """Rows are buffered and sent per entity in batches: any batch size records the same rows."""
    paths = {}
    for batch in (1, 2, 64):
        paths[batch] = tmp_path / f"b{batch}.rrd"
        with RerunSink(mode="file", path=paths[batch], design=make_design(),
                       exaggerate=EXAGGERATE, batch_steps=batch) as sink:
            for s in steps:
                sink.write(s)
        verify(paths[batch])
    one = _all_rows(paths[1])
    assert {k[2] for k in one} == set(range(N_STEPS))
    assert _all_rows(paths[2]) == one
    assert _all_rows(paths[64]) == one
    with pytest.raises(ValueError):
        RerunSink(mode="file", path=tmp_path / "z.rrd", design=make_design(), batch_steps=0)


def test_quaternion_helpers_match_scipy():
    """The sink's own rotation arithmetic is scipy's (scipy.spatial is not imported by the sink)."""
    from virtual_kc.sinks import rerun_sink as rs

    rng = np.random.default_rng(7)
    mats = [np.eye(3), Rotation.from_rotvec([np.pi, 0, 0]).as_matrix(),
            Rotation.from_rotvec([0, np.pi, 0]).as_matrix(),
            Rotation.from_rotvec([0, 0, np.pi]).as_matrix(),
            Rotation.from_rotvec([1e-9, -2e-9, 3e-10]).as_matrix()]
    mats += list(Rotation.random(50, random_state=3).as_matrix())
    mats.append(mats[-1] + 1e-7 * rng.standard_normal((3, 3)))  # not orthonormal: SVD path
    for m in mats:
        q = np.array(rs.quat_from_matrix(m))
        ref = Rotation.from_matrix(m)
        np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), ref.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(rs.quat_matrix(tuple(q)), ref.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(np.abs(q), np.abs(ref.as_quat()), atol=1e-12)
    for _ in range(50):
        p, q = Rotation.random(2, random_state=rng.integers(1 << 30)).as_quat()
        np.testing.assert_allclose(rs.quat_mul(tuple(p), tuple(q)),
                                   (Rotation.from_quat(p) * Rotation.from_quat(q)).as_quat(),
                                   atol=1e-14)
        np.testing.assert_allclose(rs.quat_as_rotvec(tuple(q)),
                                   Rotation.from_quat(q).as_rotvec(), atol=1e-12)
    for v in ([0, 0, 0], [1e-5, 2e-6, -3e-6], [0.3, -1.2, 2.0], [np.pi, 0, 0]):
        np.testing.assert_allclose(rs.quat_from_rotvec(v), Rotation.from_rotvec(v).as_quat(),
                                   atol=1e-15)
    with pytest.raises(ValueError, match="determinant"):
        rs.quat_from_matrix(np.diag([1.0, 1.0, -1.0]))


def test_import_needs_no_scipy_spatial():
    code = ("import sys\nimport virtual_kc.sinks.rerun_sink\n"
            "assert 'scipy.spatial' not in sys.modules, 'scipy.spatial imported'\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_a_design_without_spring_rods_is_recorded(tmp_path):
    """No spring rods (or no rigid links): that strip entity simply gets no rows."""
    d = make_design()
    design = DesignGeometry(hardpoints_mm=d.hardpoints_mm, links=[l for l in LINKS if l[0] != "spring"],
                            wheel_centre_key=d.wheel_centre_key, wheel_radius_mm=320.0, wheel_width_mm=200.0,
                            spring_rods=[], bushings=BUSHINGS)
    path = tmp_path / "no_rods.rrd"
    with RerunSink(mode="file", path=path, design=design) as sink:
        for i in range(N_STEPS):
            sink.write(make_step(i))
    verify(path)
    assert len(temporal_rows(path, "/suspension/deformed/links", "LineStrips3D:strips")) == N_STEPS
