"""The report of an axle reads well (issue 26, item 7), on an axle written here (not bundled, not
named "axle"): no legend, title or gradient label overlaps a panel; PNGs at least 1600 px wide;
roll channels against the roll angle; an all-zero channel says so; the model run is named; a
steer sweep on an axle has its Ackermann curve."""
from __future__ import annotations

import struct
from pathlib import Path

import pytest

from test_spin_axis import corner_text
from virtual_kc.report import plots as report
from virtual_kc.apps.run import run_sequence
from virtual_kc.model.loading import load_model


@pytest.fixture(scope="module")
def my_front(tmp_path_factory):
    d = tmp_path_factory.mktemp("front")
    (d / "sla.yaml").write_text(corner_text())
    (d / "front_of_my_car.yaml").write_text(
        "name: front_of_my_car\nunits: {length: mm, force: N, moment: N*mm, angle: deg}\n"
        "corners:\n  fl: {file: sla.yaml, suffix: _L}\n  fr: {file: sla.yaml, suffix: _R, mirror: true}\n"
        "vehicle: {wheelbase_mm: 2750, cg_height_mm: 540, brake_front_fraction: 0.65, brakes: outboard,"
        " drive_front_fraction: 1.0}\n")
    return load_model(d / "front_of_my_car.yaml")


def _png_size(p: Path):
    b = p.read_bytes()[:24]
    return struct.unpack(">II", b[16:24])


def _capture(monkeypatch):
    """Every figure the report saves: its texts, and whether any two of its parts overlap."""
    seen = []
    orig = report._Canvas.save

    def save(self, path):
        fig = self.fig
        r = fig.canvas.get_renderer()
        axes = [a for a in fig.axes if a.get_visible() and a.axison]
        boxes = [(a, a.get_window_extent(r)) for a in axes]
        titles = [(a, a.title.get_window_extent(r)) for a in axes if a.get_title()]
        legends = [lg.get_window_extent(r) for lg in fig.legends]
        sup = fig._suptitle.get_window_extent(r) if fig._suptitle is not None else None
        clashes = []
        for a, t in titles:  # a panel's gradient label against every other panel
            clashes += [(a.get_ylabel(), b.get_ylabel()) for b, bb in boxes if b is not a and t.overlaps(bb)]
            if sup is not None and t.overlaps(sup):
                clashes.append((a.get_ylabel(), "suptitle"))
        for lg in legends:
            clashes += [("legend", b.get_ylabel()) for b, bb in boxes if lg.overlaps(bb)]
            if sup is not None and lg.overlaps(sup):
                clashes.append(("legend", "suptitle"))
        seen.append({"path": Path(path).name, "sup": fig._suptitle.get_text() if fig._suptitle else "",
                     "xlabels": [a.get_xlabel() for a in axes], "texts": [t.get_text() for a in axes for t in a.texts],
                     "clashes": clashes})
        return orig(self, path)
    monkeypatch.setattr(report._Canvas, "save", save)
    return seen


def test_the_roll_report_of_my_axle_reads_well(my_front, tmp_path, monkeypatch):
    seen = _capture(monkeypatch)
    out = run_sequence("roll", model=my_front, out_dir=tmp_path / "roll", mcap=False, rerun=None, progress=False)
    assert out.exit_code == 0
    pngs = sorted((tmp_path / "roll" / "plots").glob("*.png"))
    assert pngs
    for p in pngs:
        assert _png_size(p)[0] >= 1600, p.name
    ch = next(s for s in seen if s["path"].startswith("roll_") and "geometry" not in s["path"])
    assert ch["clashes"] == [], ch["clashes"]
    assert "front_of_my_car" in ch["sup"]  # the model actually run
    assert set(x for x in ch["xlabels"] if x) == {"roll_angle_deg"}  # roll channels against the roll angle
    for s in seen:
        assert s["clashes"] == [], (s["path"], s["clashes"])
    html = (tmp_path / "roll" / "report.html").read_text()
    assert "front_of_my_car" in html


def test_an_all_zero_channel_says_so(tmp_path, monkeypatch):
    """A wheel channel that is numerically zero in every step (here dWheelbase_mm set to at most
    1e-13 in the rows of a lateral run) is drawn as "zero in every step", not at a 1e-15 scale."""
    from virtual_kc.kc.rows import read_csv
    seen = _capture(monkeypatch)
    out = run_sequence("lateral", out_dir=tmp_path / "lat", mcap=False, rerun=None, progress=False, plots=False)
    rows = read_csv(tmp_path / "lat" / "results.csv")
    for r in rows:
        r["dWheelbase_mm"] = repr(3e-15 * float(r["step"]))  # numerically zero
    report.write_plots(rows, out.meta, tmp_path / "plots")
    ch = next(s for s in seen if s["path"].startswith("lateral_"))
    assert any(t.startswith("zero in every step") for t in ch["texts"]), ch["texts"]
    assert sum(t.startswith("zero in every step") for t in ch["texts"]) == 1


def test_a_steer_sweep_on_my_axle_draws_its_ackermann_curve(my_front, tmp_path, monkeypatch):
    seen = _capture(monkeypatch)
    out = run_sequence("steer", model=my_front, out_dir=tmp_path / "steer", mcap=False, rerun=None, progress=False)
    assert out.exit_code == 0
    p = tmp_path / "steer" / "plots" / "steer_ackermann.png"
    assert p.is_file() and _png_size(p)[0] >= 1600
    ack = next(s for s in seen if s["path"] == "steer_ackermann.png")
    assert "Ackermann" in ack["sup"] and "front_of_my_car" in ack["sup"]
    assert not (tmp_path / "steer" / "plots" / "steer_rack_mm.png").stat().st_size == 0
    # a single corner has no Ackermann
    run_sequence("steer", out_dir=tmp_path / "corner", mcap=False, rerun=None, progress=False)
    assert not (tmp_path / "corner" / "plots" / "steer_ackermann.png").exists()
