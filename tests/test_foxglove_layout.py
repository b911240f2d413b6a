"""The Foxglove layouts foxglove/virtual_kc.json (issue 12, item 6) and virtual_kc_axle.json
against recorded runs.

The layout is Foxglove's layout JSON (``configById``, ``layout`` a react-mosaic tree of panel
ids ``<Type>!<id>``). Every message path it names is evaluated here on the messages of a real
recording (the MCAP of a lateral run on the default model; of a roll run on the double-wishbone
axle for the axle layout), with the subset of Foxglove's
message-path syntax the layout uses: ``/topic.field.sub[3]``, ``[:]`` and ``{field=="value"}``.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from virtual_kc.sinks.mcap_reader import deserialize, iter_messages

REPO = Path(__file__).resolve().parents[1]
LAYOUT = REPO / "foxglove" / "virtual_kc.json"
AXLE_LAYOUT = REPO / "foxglove" / "virtual_kc_axle.json"
AXLE_MODEL = "double_wishbone_axle.yaml"
WHEELS = ("front_left", "front_right")
NS = "/virtual_kc"
#: how many bushings the layout plots: the most loaded ones of the recorded lateral run
N_BUSHINGS = 3

_TOPIC = re.compile(r"(/[A-Za-z0-9_]+)+")
_PART = re.compile(r'\.([A-Za-z0-9_]+)|\[(-?\d+)\]|\[:\]|\{([A-Za-z0-9_]+)=="([^"]*)"\}')


def _layout(path=LAYOUT):
    return json.loads(path.read_text())


def _panels(node):
    """The panel ids of a react-mosaic tree, left to right."""
    if isinstance(node, str):
        return [node]
    assert set(node) <= {"direction", "first", "second", "splitPercentage"}, node
    assert node["direction"] in ("row", "column") and 0 < node.get("splitPercentage", 50) < 100
    return _panels(node["first"]) + _panels(node["second"])


def _split_path(path: str):
    """``/a/b.c[1]{d=="e"}`` -> (``/a/b``, [("name", "c"), ("index", 1), ("filter", "d", "e")])."""
    m = _TOPIC.match(path)
    assert m, path
    parts, rest = [], path[m.end():]
    while rest:
        p = _PART.match(rest)
        assert p, f"{path}: cannot parse {rest!r}"
        if p.group(1):
            parts.append(("name", p.group(1)))
        elif p.group(2):
            parts.append(("index", int(p.group(2))))
        elif p.group(3):
            parts.append(("filter", p.group(3), p.group(4)))
        else:
            parts.append(("all",))
        rest = rest[p.end():]
    return m.group(0), parts


def _evaluate(msg, parts):
    """The values a message path selects in ``msg`` (a list: slices and filters give many)."""
    values = [msg]
    for part in parts:
        out = []
        for v in values:
            if part[0] == "name":
                out.append(getattr(v, part[1]))
            elif part[0] == "index":
                out.append(v[part[1]])
            elif part[0] == "all":
                out.extend(v)
            elif str(getattr(v, part[1])) == part[2]:
                out.append(v)
        values = out
    return values


def _message_paths(layout):
    """(panel id, path, label) of every message path in the layout."""
    out = []
    for pid, cfg in layout["configById"].items():
        for p in cfg.get("paths", []):
            out.append((pid, p["value"], p.get("label")))
        if "topicPath" in cfg:
            out.append((pid, cfg["topicPath"], None))
    return out


def test_layout_is_foxglove_layout_json_with_the_expected_panels():
    layout = _layout()
    assert {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"} <= set(layout)
    panels = _panels(layout["layout"])
    assert len(panels) == len(set(panels)) and set(panels) == set(layout["configById"])
    types = [pid.split("!", 1)[0] for pid in panels]
    assert all("!" in pid and pid.split("!", 1)[1] for pid in panels)
    assert types.count("3D") == 1 and types.count("Plot") == 2 + N_BUSHINGS
    assert {"Table", "RawMessages"} & set(types)
    three_d = layout["configById"][panels[types.index("3D")]]
    assert three_d["followTf"] == "vehicle"
    assert three_d["topics"][f"{NS}/geometry"]["visible"] is True
    for pid in panels:
        cfg = layout["configById"][pid]
        if pid.startswith("Plot!"):
            # against the step stamp: the header stamp, identical on every topic of a step
            assert cfg["xAxisVal"] == "timestamp"
            assert cfg["paths"] and all(p["timestampMethod"] == "headerStamp" and p["enabled"]
                                        for p in cfg["paths"])
    status = [t for pid, path, _ in _message_paths(layout) if not pid.startswith("Plot!")
              for t in [_split_path(path)[0]]]
    assert status and set(status) == {f"{NS}/status"}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """topic -> [deserialized message, ...] of a recorded lateral run (default model)."""
    from virtual_kc.apps.run import run_sequence

    run_dir = tmp_path_factory.mktemp("foxglove") / "run"
    out = run_sequence("lateral", out_dir=run_dir, rerun=None, plots=False, mcap=True)
    assert out.exit_code == 0
    msgs = {}
    for m in iter_messages(run_dir / "bag"):
        msgs.setdefault(m.topic, []).append(deserialize(m.msgtype, m.data))
    return msgs


def _check_every_path(layout, recording):
    topics = {_split_path(path)[0] for _, path, _ in _message_paths(layout)}
    topics |= set(layout["configById"]["3D!vkc_geometry"]["topics"])
    missing = topics - set(recording)
    assert not missing, f"topics the layout names but the recording lacks: {sorted(missing)}"
    for pid, path, label in _message_paths(layout):
        topic, parts = _split_path(path)
        for msg in recording[topic]:
            values = _evaluate(msg, parts)
            assert values, (pid, path)
            if pid.startswith("Plot!"):
                assert len(values) == 1 and math.isfinite(values[0]), (pid, path, values)
        if topic.endswith("/channels"):
            # a JointState position[i] is the channel name[i]: the label the plot shows (an
            # axle's wheel channels carry the wheel's name in the label, not in the message)
            index = parts[-1][1]
            names = {m.name[index] for m in recording[topic]}
            wheel = topic[len(NS) + 1:].split("/", 1)[0]
            assert names == {label.removeprefix(f"{wheel}.") if wheel in WHEELS else label}, (path, label)
        if pid.startswith("Table!") or pid.startswith("RawMessages!"):
            # the step's solver status, not the CSV row
            first = recording[topic][0]
            keys = {kv.key for v in _evaluate(first, parts) for kv in
                    (v if isinstance(v, list) else v.values)}
            assert {"converged", "iterations", "residual_N", "progress"} <= keys, (path, keys)
    for msg in recording[f"{NS}/geometry"]:
        assert {mk.header.frame_id for mk in msg.markers} == {"vehicle"}


def test_every_path_of_the_layout_resolves_in_a_recorded_run(recording):
    _check_every_path(_layout(), recording)


@pytest.fixture(scope="module")
def axle_recording(tmp_path_factory):
    """topic -> [deserialized message, ...] of a recorded roll run of the double-wishbone axle."""
    from virtual_kc import load_model
    from virtual_kc.apps.run import run_sequence
    from virtual_kc.kc.sequence_file import load_sequence

    run_dir = tmp_path_factory.mktemp("foxglove_axle") / "run"
    out = run_sequence(load_sequence("roll").thinned(5), model=load_model(AXLE_MODEL), out_dir=run_dir,
                       rerun=None, plots=False, mcap=True, progress=False)
    assert out.exit_code == 0
    msgs = {}
    for m in iter_messages(run_dir / "bag"):
        msgs.setdefault(m.topic, []).append(deserialize(m.msgtype, m.data))
    return msgs


def test_the_axle_layout_overlays_left_and_right_and_plots_the_roll(axle_recording):
    """The axle layout: toe, camber and wheel travel of both wheels overlaid, the roll angle and
    moment with the bar's twist and torque; every path resolves on a recorded roll run, and the
    roll it shows is a roll: opposite wheel travel and a roll moment growing with the angle."""
    layout = _layout(AXLE_LAYOUT)
    panels = _panels(layout["layout"])
    assert len(panels) == len(set(panels)) and set(panels) == set(layout["configById"])
    types = [pid.split("!", 1)[0] for pid in panels]
    assert types.count("3D") == 1 and types.count("Plot") == 5 and {"Table", "RawMessages"} <= set(types)
    _check_every_path(layout, axle_recording)
    per_wheel = [pid for pid, path, _ in _message_paths(layout) if "/wheel/channels" in path]
    for pid in set(per_wheel):  # each per-wheel plot has both wheels, same channel
        paths = [p["value"] for p in layout["configById"][pid]["paths"]]
        assert sorted(_split_path(p)[0].split("/")[2] for p in paths) == sorted(WHEELS), pid
        assert len({_split_path(p)[1][-1] for p in paths}) == 1, pid
    dz = [layout["configById"]["Plot!vkc_dz"]["paths"][i]["value"] for i in range(2)]
    last = [_evaluate(axle_recording[_split_path(p)[0]][-1], _split_path(p)[1])[0] for p in dz]
    assert last[0] == pytest.approx(-last[1], rel=0.02) and abs(last[0]) > 0.01  # opposite, > 10 mm
    angle, moment = (_split_path(layout["configById"][pid]["paths"][0]["value"])
                     for pid in ("Plot!vkc_roll_angle", "Plot!vkc_roll_moment"))
    series = [(abs(_evaluate(a, angle[1])[0]), abs(_evaluate(m, moment[1])[0]))
              for a, m in zip(axle_recording[angle[0]], axle_recording[moment[0]])]
    big = max(series)
    assert big[0] > 0.01 and big[1] > 100.0  # > 0.6 deg, > 100 N*m at the largest roll


def test_the_bushings_plotted_are_the_most_loaded_of_the_run(recording):
    """Peak force magnitude over the lateral run: every plotted bushing carries at least as much
    as every bushing left out (1 N for ties, e.g. the two ends of the spring)."""
    layout = _layout()
    plotted = {_split_path(path)[0].rsplit("/", 1)[1] for pid, path, _ in _message_paths(layout)
               if "/bushings/" in path}
    peak = {}
    for topic, msgs in recording.items():
        if topic.startswith(f"{NS}/bushings/"):
            peak[topic.rsplit("/", 1)[1]] = max(math.hypot(m.wrench.force.x, m.wrench.force.y,
                                                           m.wrench.force.z) for m in msgs)
    assert len(plotted) == N_BUSHINGS and plotted <= set(peak)
    left_out = set(peak) - plotted
    assert min(peak[b] for b in plotted) >= max(peak[b] for b in left_out) - 1.0, peak
    for pid, path, label in _message_paths(layout):
        if "/bushings/" in path:  # Fx, Fy, Fz of the bushing's wrench, labelled as such
            axis = _split_path(path)[1][-1][1]
            assert label.endswith(f".F{axis}_N") and path.endswith(f"wrench.force.{axis}")
