"""Validity warnings (virtual_kc/kc/validity.py): a converged step outside the range where the
model means something is flagged, on every output, and the run still exits 0.

One test per kind of warning (table_range, valid_range, deflection_limit, stop_travel), each
checking that exactly the deflections beyond their range are flagged, with the solver's own
deflection and the range's end; then the outputs of one run with an out-of-range step (the
issue's 900 mm of rebound on the paper's double wishbone): results.csv, summary.json, the ROS
``status`` messages in the recording, the report and the CLI's last lines.
"""
from __future__ import annotations

import csv
import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.errors import ConfigError
from virtual_kc.kc.stream import step_record
from virtual_kc.analysis.validity import (DEFAULT_LIMITS, KINDS, ValidityLimits, kinds_of_text, step_warnings,
                                    summary_line, warnings_from_text, warnings_text)
from virtual_kc.model.curves import CurveLimit, parse_curve, stop_curve, table_curve
from virtual_kc.model.loading import model_from_text
from virtual_kc.model.elements import DIRECTIONS
from virtual_kc.model.yamlio import Field
from virtual_kc.resources import resolve_resource

DW = Path(resolve_resource("double_wishbone.yaml", "config")).read_text(encoding="utf-8")
DW_NL = Path(resolve_resource("double_wishbone_nonlinear.yaml", "config")).read_text(encoding="utf-8")
CHASSIS_SIDE = "  chassis_side:\n    x: 1000\n    y: 2000\n    z: 3000\n"
LATERAL = (0.0, -4000.0, 4709.0)  # N at the contact patch: the lateral sequence's peak with the static load


def _edit(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def _dw_with(x="1000", y="2000", z="3000"):
    return model_from_text(_edit(DW, CHASSIS_SIDE, f"  chassis_side:\n    x: {x}\n    y: {y}\n    z: {z}\n"),
                           file="dw_edit.yaml")


def _flagged(warnings, kind):
    return {(w.element, w.direction) for w in warnings if w.kind == kind}


def _chassis_side(model):
    return [b.name for b in model.bushings if b.curves == model.bushing("UAFc").curves]


# ------------------------------------------------------------------------------------------------
# One test per kind
# ------------------------------------------------------------------------------------------------
def test_no_warning_at_the_design_state_and_under_the_bundled_lateral_load():
    m = load_model("double_wishbone.yaml")
    for load in (LoadCase.zero(), LoadCase.at_wheel(m, LATERAL)):
        r = solve(m, load)
        assert r.converged and step_warnings(m, r) == ()


def test_table_range_flags_exactly_the_deflections_beyond_the_table():
    """A linear table of the same 3000 N/mm rate, measured to +-1 mm: the solution is the linear
    model's (a table extrapolates with its end slope) and each chassis-side z deflection beyond
    1 mm, only those, is flagged; with a clearance of 0.5 mm the table ends move out to 1.5 mm."""
    ref_model = load_model("double_wishbone.yaml")
    ref = solve(ref_model, LoadCase.at_wheel(ref_model, LATERAL))
    m = _dw_with(z="{type: table, points: [[-1, -3000], [0, 0], [1, 3000]]}")
    r = solve(m, LoadCase.at_wheel(m, LATERAL))
    assert r.converged
    np.testing.assert_allclose(r.x, ref.x, rtol=0, atol=1e-9)  # the range changes no force
    w = step_warnings(m, r)
    want = {(n, "z") for n in _chassis_side(m) if abs(r.bushings[n].deformation_local[2]) > 1.0}
    assert want and want != {(n, "z") for n in _chassis_side(m)}, "the load must deflect some, not all"
    assert _flagged(w, "table_range") == want and {x.kind for x in w} == {"table_range"}
    for x in w:
        u = r.bushings[x.element].deformation_local[2]
        assert x.value == u and x.limit == math.copysign(1.0, u) and x.unit == "mm"
        assert x.text.startswith(f"table_range: bushing {x.element} z deflection ")
    # with a clearance the table's ends move out by the clearance, as the curve does (a dead band
    # at the design position would make this model a mechanism: checked on the curve itself)
    spec = {"type": "table", "clearance": 0.5, "points": [[-1, -3000], [0, 0], [1, 3000]]}
    lim = parse_curve(Field(spec, "c.yaml", 1, "x"), "N/mm").limits
    assert [(x.kind, x.lo, x.hi) for x in lim] == [("table_range", -1.5, 1.5)]
    # a table measured to +-3 mm covers every deflection of this load: nothing is flagged
    m3 = _dw_with(z="{type: table, points: [[-3, -9000], [0, 0], [3, 9000]]}")
    r3 = solve(m3, LoadCase.at_wheel(m3, LATERAL))
    assert r3.converged and max(abs(r3.bushings[n].deformation_local[2]) for n in _chassis_side(m3)) > 2.0
    assert step_warnings(m3, r3) == ()


def test_valid_range_flags_deflections_outside_it_and_replaces_the_default_limit():
    """valid_range is on the bushing's own deflection (clearance included, not moved by it)."""
    ref_model = load_model("double_wishbone.yaml")
    ref = solve(ref_model, LoadCase.at_wheel(ref_model, LATERAL))
    m = _dw_with(y="{type: linear, rate: 2000, valid_range: [-1.5, 0.5]}")
    r = solve(m, LoadCase.at_wheel(m, LATERAL))
    np.testing.assert_allclose(r.x, ref.x, rtol=0, atol=1e-9)
    w = step_warnings(m, r)
    dev = {n: r.bushings[n].deformation_local[1] for n in _chassis_side(m)}
    want = {(n, "y") for n, u in dev.items() if not -1.5 <= u <= 0.5}
    assert any(u > 0.5 for u in dev.values()) and any(u < -1.5 for u in dev.values()), dev
    assert len(want) < len(dev), dev
    assert _flagged(w, "valid_range") == want and len(w) == len(want)
    for x in w:
        assert x.limit == (0.5 if x.value > 0.5 else -1.5) and "outside its valid_range (-1.5 to 0.5 mm)" in x.text
    # with a clearance the valid_range stays where it was written
    spec = {"type": "linear", "rate": 2000, "clearance": 0.2, "valid_range": [-1.5, 0.5]}
    lim = parse_curve(Field(spec, "c.yaml", 1, "y"), "N/mm").limits
    assert [(x.kind, x.lo, x.hi) for x in lim] == [("valid_range", -1.5, 0.5)]
    # a valid_range wider than the default limit allows more than 25 mm in its direction
    wide = _dw_with(z="{type: linear, rate: 3000, valid_range: [-1000, 1000]}")
    rw = solve(wide, LoadCase(wheel_travel_mm=-900.0))
    assert rw.converged
    ww = step_warnings(wide, rw)
    base = load_model("double_wishbone.yaml")
    wb = step_warnings(base, solve(base, LoadCase(wheel_travel_mm=-900.0)))
    chassis_z = {(n, "z") for n in _chassis_side(wide)}
    assert _flagged(wb, "deflection_limit") & chassis_z, "the default limit flags these z deflections"
    assert not _flagged(ww, "deflection_limit") & chassis_z and not _flagged(ww, "valid_range")
    assert _flagged(ww, "deflection_limit") == _flagged(wb, "deflection_limit") - chassis_z  # the others stay


def test_deflection_limit_by_default_25_mm_and_30_deg():
    """The issue's case: 900 mm of rebound on the paper's double wishbone converges; every
    direction beyond 25 mm or 30 deg is flagged, nothing else; the limits are parameters."""
    m = load_model("double_wishbone.yaml")
    r = solve(m, LoadCase(wheel_travel_mm=-900.0))
    assert r.converged
    assert (DEFAULT_LIMITS.translation_mm, DEFAULT_LIMITS.rotation_deg) == (25.0, 30.0)
    w = step_warnings(m, r)
    want = set()
    for b in m.bushings:
        q = r.bushings[b.name].deformation_local
        for k, d in enumerate(DIRECTIONS):
            if abs(q[k]) > (25.0 if k < 3 else 30.0):
                want.add((b.name, d))
    assert len(want) > 10 and _flagged(w, "deflection_limit") == want and len(w) == len(want)
    rot = [x for x in w if x.unit == "deg"]
    assert rot and all(abs(x.limit) == 30.0 and abs(x.value) > 30.0 for x in rot)
    # the spring rods' own axial deformation has no default limit
    assert not any(x.direction == "axial" for x in w)
    assert step_warnings(m, r, ValidityLimits(translation_mm=1e4, rotation_deg=360.0)) == ()
    # 60 mm of rebound (the bounce sequence's end) is inside the model's range
    r60 = solve(m, LoadCase(wheel_travel_mm=-60.0))
    assert r60.converged and step_warnings(m, r60) == ()


NL_BUMP = "    bump_stop:                               # Eq. 95: ((u - cl)^5 + 1000 (u - cl)) * 0.2 N beyond cl = 40 mm\n      clearance_mm: 40\n"


def test_stop_travel_of_a_bump_stop_given_by_travel_mm():
    """The nonlinear double wishbone's bump stop (clearance 40 mm) with a physical travel of
    5 mm: flagged when the spring is compressed beyond 45 mm, not at the stop's first contact."""
    m = model_from_text(_edit(DW_NL, NL_BUMP, NL_BUMP + "      travel_mm: 5\n"), file="dw_nl_travel.yaml")
    ua = {}
    for travel in (80.0, 100.0):
        r = solve(m, LoadCase(wheel_travel_mm=travel))
        assert r.converged
        ua[travel] = r.spring_rods["spring"].axial_deformation_mm
        w = [x for x in step_warnings(m, r) if x.element == "spring"]
        if ua[travel] > 45.0:
            assert [(x.kind, x.direction, x.limit) for x in w] == [("stop_travel", "axial", 45.0)]
            assert w[0].value == ua[travel]
            assert "spring rod spring axial deformation" in w[0].text and "bump stop's physical travel" in w[0].text
        else:
            assert w == []
    assert 40.0 < ua[80.0] < 45.0 < ua[100.0], ua  # engaged in both, beyond the travel in one
    # the bundled model gives no travel: its polynomial stop has no range, nothing is flagged
    base = load_model("double_wishbone_nonlinear.yaml")
    rb = solve(base, LoadCase(wheel_travel_mm=100.0))
    assert not [x for x in step_warnings(base, rb) if x.element == "spring"]


def test_stop_travel_of_a_rebound_stop_given_by_its_table():
    """A rebound stop at 50 mm whose table ends at -20 mm: its physical travel ends at
    ua = -70 mm (kind stop_travel). The table, not travel_mm, sets it here."""
    rebound = ("      curve: {type: polynomial, coefficients: [200, 0, 0, 0, 0.2]}\n"
               "    rebound_stop:\n      clearance_mm: 50\n"
               "      curve: {type: table, points: [[-20, -2000], [0, 0], [5, 100]]}\n")
    text = _edit(DW_NL, "      curve: {type: polynomial, coefficients: [200, 0, 0, 0, 0.2]}\n", rebound)
    m = model_from_text(text, file="dw_nl_rebound.yaml")
    seen = set()
    for travel in (-100.0, -160.0):
        r = solve(m, LoadCase(wheel_travel_mm=travel))
        assert r.converged
        u = r.spring_rods["spring"].axial_deformation_mm
        w = [x for x in step_warnings(m, r) if x.element == "spring"]
        beyond = u < -70.0
        seen.add(beyond)
        assert [(x.kind, x.limit) for x in w] == ([("stop_travel", -70.0)] if beyond else [])
        if beyond:
            assert "rebound stop's physical travel (down to -70 mm)" in w[0].text
    assert seen == {True, False}


def test_stop_limits_follow_the_stop_side_and_clearance():
    """travel_mm and a table's end give the stop's physical travel on its own side only."""
    t = table_curve([(-10, -500), (0, 0), (8, 400)])
    inf = math.inf
    assert stop_curve(t, 30, "bump").limits == (CurveLimit("stop_travel", -inf, 38.0, "bump stop"),)
    assert stop_curve(t, 30, "rebound").limits == (CurveLimit("stop_travel", -40.0, inf, "rebound stop"),)
    both = stop_curve(t, 30, "bump", travel_mm=5.0).limits
    assert both == (CurveLimit("table_range", -inf, 38.0, "bump stop"), CurveLimit("stop_travel", -inf, 35.0, "bump stop"))


def test_valid_range_and_travel_errors_name_the_line_and_field():
    bad = _edit(DW, CHASSIS_SIDE, "  chassis_side:\n    x: {type: linear, rate: 1000, valid_range: [0.5, 3]}\n"
                "    y: 2000\n    z: 3000\n")
    with pytest.raises(ConfigError) as e:
        model_from_text(bad, file="dw_bad.yaml")
    line = bad.splitlines().index("    x: {type: linear, rate: 1000, valid_range: [0.5, 3]}") + 1
    assert (e.value.line, e.value.field) == (line, "bushing_types.chassis_side.x.valid_range")
    assert "lowest <= 0 <= highest" in str(e.value)
    bad = _edit(DW, CHASSIS_SIDE, CHASSIS_SIDE.replace("z: 3000", "z: {type: linear, rate: 3000, valid_range: [-1, a]}"))
    line = bad.splitlines().index("    z: {type: linear, rate: 3000, valid_range: [-1, a]}") + 1
    with pytest.raises(ConfigError, match=rf"dw_bad.yaml:{line}: bushing_types.chassis_side.z.valid_range\[1\]: "
                       "found the text 'a'"):
        model_from_text(bad, file="dw_bad.yaml")


# ------------------------------------------------------------------------------------------------
# Texts
# ------------------------------------------------------------------------------------------------
def test_warning_texts_round_trip_through_the_csv_cell():
    m = load_model("double_wishbone.yaml")
    r = solve(m, LoadCase(wheel_travel_mm=-900.0))
    w = step_warnings(m, r)
    cell = warnings_text(w)
    assert "\n" not in cell and kinds_of_text(cell) == [x.kind for x in w] and set(kinds_of_text(cell)) <= set(KINDS)
    assert [x.text for x in warnings_from_text(cell)] == [x.text for x in w]
    assert warnings_text(()) == "" and kinds_of_text("") == [] and warnings_from_text("") == ()
    rec = step_record(1, "t/001", "t", {"wheel_travel_mm": -900.0}, r)
    assert rec.converged and rec.warnings == w


def test_ros_status_is_warn_with_the_reason():
    pytest.importorskip("diagnostic_msgs")
    from diagnostic_msgs.msg import DiagnosticStatus

    from virtual_kc.kc.rows import row_of
    from virtual_kc.sinks.ros_messages import status_message
    from virtual_kc.sinks.ros_topics import ROW_STATUS, STEP_STATUS
    m = load_model("double_wishbone.yaml")
    ok = step_record(0, "t/000", "t", {}, solve(m, LoadCase.at_wheel(m, LATERAL)))
    bad = step_record(1, "t/001", "t", {}, solve(m, LoadCase(wheel_travel_mm=-900.0)))
    for rec, level in ((ok, DiagnosticStatus.OK), (bad, DiagnosticStatus.WARN)):
        msg = status_message(rec, stamp=None, n_steps=2, row=row_of(rec))
        st = {s.name: s for s in msg.status}
        kv = {v.key: v.value for v in st[STEP_STATUS].values}
        assert st[STEP_STATUS].level == st[ROW_STATUS].level == level
        assert kv["converged"] == "true" and kv["published"] == "true"
        assert kv["warnings"] == warnings_text(rec.warnings)
        assert {v.key: v.value for v in st[ROW_STATUS].values}["warnings"] == kv["warnings"]
    assert st[STEP_STATUS].message.startswith(f"converged; outside the model's validity ({len(bad.warnings)}): "
                                              "deflection_limit: bushing ")


# ------------------------------------------------------------------------------------------------
# End to end: one run with an out-of-range step
# ------------------------------------------------------------------------------------------------
REBOUND_900 = textwrap.dedent("""\
    name: rebound_900
    description: the design position, the bounce sequence's 60 mm of rebound, then 900 mm
    model: double_wishbone.yaml
    base: {wheel_travel_mm: 0}
    phases:
      - name: travel
        steps:
          - {label: design}
          - {label: rebound_60, wheel_travel_mm: -60}
          - {label: rebound_900, wheel_travel_mm: -900}
    """)


@pytest.fixture(scope="module")
def rebound_run(tmp_path_factory):
    """``virtual-kc run`` of REBOUND_900 in this process: (run dir, exit code, stdout)."""
    import contextlib
    import io

    from virtual_kc.cli import main
    tmp = tmp_path_factory.mktemp("rebound")
    seq = tmp / "rebound_900.yaml"
    seq.write_text(REBOUND_900, encoding="utf-8")
    run_dir = tmp / "run"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(["run", "--sequence", str(seq), "--out", str(run_dir), "--no-rerun", "--progress", "off"])
    return run_dir, rc, out.getvalue()


def test_run_with_an_out_of_range_step_exits_0_and_says_so_once(rebound_run):
    run_dir, rc, stdout = rebound_run
    assert rc == 0, stdout
    lines = stdout.splitlines()
    warn = [ln for ln in lines if "WARNING" in ln]
    assert len(warn) == 1 and lines[-2] == warn[0], stdout
    assert warn[0].strip().startswith("WARNING: 1 of 3 steps outside the model's validity (deflection_limit ")
    assert "first: step 2 rebound_900: deflection_limit: bushing " in warn[0]


def test_run_with_an_out_of_range_step_csv_summary_report(rebound_run):
    run_dir, _, _ = rebound_run
    with open(run_dir / "results.csv", encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[-1] == "warnings"
    assert [r["converged"] for r in rows] == ["true"] * 3
    assert [bool(r["warnings"]) for r in rows] == [False, False, True]
    kinds = kinds_of_text(rows[2]["warnings"])
    assert kinds and set(kinds) == {"deflection_limit"}
    s = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    assert s["status"] == "complete" and s["steps"]["all_converged"] is True
    assert s["warnings"] == {"steps": 1, "by_kind": {"deflection_limit": len(kinds)},
                             "first_steps": [{"step": 2, "label": "rebound_900", "warnings": rows[2]["warnings"]}]}
    html = (run_dir / "report.html").read_text(encoding="utf-8")
    assert "<h2>Validity warnings</h2>" in html and "1 of 3 steps are outside" in html


def test_run_with_an_out_of_range_step_status_in_the_recording(rebound_run):
    from virtual_kc.sinks.mcap_reader import deserialize, iter_messages
    from virtual_kc.sinks.ros_topics import STEP_STATUS
    run_dir, _, _ = rebound_run
    levels = []
    for m in iter_messages(run_dir / "bag"):
        if m.topic.endswith("/status"):
            st = {s.name: s for s in deserialize(m.msgtype, m.data).status}[STEP_STATUS]
            levels.append((st.level, st.message.split(": ")[0]))
    assert levels == [(b"\x00", "converged"), (b"\x00", "converged"),
                      (b"\x01", "converged; outside the model's validity (%d)" % len(
                          kinds_of_text(_row(run_dir, 2)["warnings"])))]


def _row(run_dir, i):
    with open(run_dir / "results.csv", encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))[i]


@pytest.mark.ros
@pytest.mark.slow
def test_live_status_topic_is_warn_with_the_reason(tmp_path, ros_env):
    """The rig publishes the out-of-range step with level WARN and the reason on ``status``, as
    the example bench subscriber shows it; the rig still exits 0."""
    import subprocess
    import sys

    import os

    seq = tmp_path / "rebound_900.yaml"
    seq.write_text(REBOUND_900, encoding="utf-8")
    ns = f"/validity_{os.getpid()}"  # apart from any other rig on this ROS domain
    sub = subprocess.Popen([sys.executable, str(Path(__file__).resolve().parents[1] / "examples" / "bench_subscriber.py"),
                            "--timeout", "40", "--namespace", ns], env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        assert sub.stderr.readline().strip() == "READY"
        rig = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", "--sequence", str(seq), "--out",
                              str(tmp_path / "run"), "--no-rerun", "--ros-args", "-r", f"__ns:={ns}"], env=ros_env, stdin=subprocess.DEVNULL,
                             capture_output=True, text=True, timeout=60)
        out, err = sub.communicate(timeout=45)
    finally:
        if sub.poll() is None:
            sub.kill()
    assert rig.returncode == 0, rig.stderr
    # printed as `virtual-kc run` prints it, under the run's gradients
    assert [ln for ln in rig.stdout.splitlines() if "WARNING" in ln] == [
        "  " + summary_line(json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8")))]
    assert sub.returncode == 0, err
    steps = [ln for ln in out.splitlines() if ln.startswith("step ")]
    warnings = _row(tmp_path / "run", 2)["warnings"]
    assert steps == ["step 0 design OK converged", "step 1 rebound_60 OK converged",
                     f"step 2 rebound_900 WARN converged; outside the model's validity "
                     f"({len(kinds_of_text(warnings))}): {warnings}"], out


def test_the_in_range_shortcut_gives_what_the_direction_by_direction_check_gives(monkeypatch):
    """step_warnings first compares every deflection with the intersection of its ranges at once
    and returns nothing when all are inside; otherwise it checks direction by direction. On
    deflections drawn around every range end of a model with tables, valid ranges, stops and
    default limits, the shortcut (on) and the direction-by-direction check alone (off) agree."""
    from types import SimpleNamespace

    from virtual_kc.analysis import validity

    m = _dw_with(x="{type: linear, rate: 1000, valid_range: [-0.4, 0.6]}",
                 z="{type: table, points: [[-1, -3000], [0, 0], [1, 3000]]}")
    lo, hi = validity._in_range_box(m, DEFAULT_LIMITS)
    assert np.isfinite(lo).all() and np.isfinite(hi).all() and (lo < hi).all()
    rng = np.random.default_rng(3)
    n_in = n_out = 0
    for k in range(400):
        # within 2 % of the box (mostly inside) or up to 1.3 times it (often outside), a NaN now and then
        scale = 0.98 if k % 2 else 1.3
        q = rng.uniform(lo * scale, hi * scale)
        if k % 37 == 0:
            q[k % len(m.bushings), k % 6] = math.nan
        state = SimpleNamespace(bushings={b.name: SimpleNamespace(deformation_local=q[j])
                                          for j, b in enumerate(m.bushings)}, spring_rods={})
        on = step_warnings(m, state)
        monkeypatch.setattr(validity, "_in_range_box", lambda model, limits: (np.full_like(lo, np.nan),) * 2)
        off = step_warnings(m, state)
        monkeypatch.undo()
        assert on == off, k
        n_in += not off
        n_out += bool(off)
    assert n_in > 50 and n_out > 50, (n_in, n_out)
