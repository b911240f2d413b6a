"""``rig --live --profile plant`` end to end, and ``virtual-kc run --commands`` on its run folder.

The rig and the example client examples/plant_client.py (rclpy alone: it decodes every plant
answer with ``deserialize_message``) run as separate processes (timeouts everywhere; no timing
is asserted), on a corner written here (``my_plant_rig_corner.yaml``, its own name and
hardpoints) and on the bundled axle (every wheel's pose):

- every command gets one plant answer with its stamp, in order; the names are those documented,
  the status solved / not converged / rejected as the command deserves, never NaN;
- the full answer (``status`` of the full profile, every topic, the CSV row) comes for answers
  0, N, 2N, ... (and the ERROR status of a refused command), and equals the offline rebuild's;
- the run's MCAP holds every command and every plant answer; ``virtual-kc run --commands``
  rebuilds every command's full answer, and its plant answers equal the live ones bit for bit.
"""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from virtual_kc import cli, load_model
from virtual_kc.kc.plant import NOT_CONVERGED, REJECTED, SOLVED, plant_names
from virtual_kc.kc.rows import read_csv
from virtual_kc.resources import resolve_resource
from virtual_kc.sinks.mcap_reader import is_finished, iter_messages, read_metadata
from virtual_kc.sinks.mcap_sink import mcap_path_of

REPO = Path(__file__).resolve().parents[1]
CLIENT = REPO / "examples" / "plant_client.py"
NS = "/virtual_kc"
FZ = 4709.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _corner_file(d: Path) -> Path:
    text = resolve_resource("double_wishbone.yaml", "config").read_text(encoding="utf-8")
    for a, b in {"UAW:  [-30, 660, 450]": "UAW:  [-30, 672, 446]", "WC:   [0, 750, 320]": "WC:   [0, 762, 322]",
                 "CP:   [0, 750, 0]": "CP:   [0, 762, 0]", "TRw:  [100, 660, 450]": "TRw:  [100, 672, 448]"}.items():
        assert a in text, a
        text = text.replace(a, b)
    path = d / "my_plant_rig_corner.yaml"
    path.write_text(text.replace("name: paper_double_wishbone_linear", "name: my_plant_rig_corner", 1),
                    encoding="utf-8")
    return path


def _start_rig(args, env):
    rig = subprocess.Popen([sys.executable, "-m", "virtual_kc.ros.rig", "--live", "--profile", "plant", *args],
                           env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = rig.stdout.readline()
    if "ready" not in line:
        rig.kill()
        out, err = rig.communicate(timeout=10)
        pytest.fail(f"the plant rig did not start: {line}{out}\n{err[-3000:]}")
    return rig


def _stop_rig(rig, sig=signal.SIGINT):
    rig.send_signal(sig)
    try:
        return rig.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        rig.kill()
        out, err = rig.communicate(timeout=10)
        pytest.fail(f"the plant rig did not stop: {err[-3000:]}")


def _client(commands, tmp_path, env, rate):
    cmd_file = tmp_path / "commands.json"
    cmd_file.write_text(json.dumps([{"name": n, "position": v} for n, v in commands]))
    out = tmp_path / "answers.jsonl"
    proc = subprocess.run([sys.executable, str(CLIENT), "--commands", str(cmd_file), "--rate", str(rate),
                           "--jsonl", str(out), "--timeout", "20"], env=env, capture_output=True, text=True,
                          timeout=120)
    lines = proc.stdout.strip().splitlines()
    assert lines, proc.stderr[-3000:]
    return proc, json.loads(lines[-1]), [json.loads(x) for x in out.read_text().splitlines()]


def _commands(model, n):
    cmds = []
    for k in range(n):
        fy = 3500.0 * math.sin(2 * math.pi * k / 20.0)
        if model.is_axle:
            cmds.append((["input/Fz_N", "input/Fy_N", f"input/{model.wheels[0].name}.Fx_N"], [FZ, fy, 200.0 * k]))
        else:
            cmds.append((["input/Fz_N", "input/Fy_N", "input/rack_m"], [FZ, fy, 0.003 * math.cos(k / 4.0)]))
    cmds.insert(5, (["input/Fy"], [1.0]))  # refused: an unknown input
    cmds.insert(9, (["input/Fz_N", "input/Fy_N"], [FZ, -100e3]))  # no equilibrium
    return cmds


@pytest.mark.parametrize("which", ["own_corner", "axle"])
def test_plant_profile_answers_every_command_and_the_rebuild_matches_bit_for_bit(which, tmp_path, ros_env):
    model_file = _corner_file(tmp_path) if which == "own_corner" else resolve_resource("double_wishbone_axle.yaml", "config")
    model = load_model(model_file)
    every = 4
    commands = _commands(model, 30 if which == "own_corner" else 14)
    run_dir = tmp_path / "run"
    rig = _start_rig(["--model", str(model_file), "--out", str(run_dir), "--full-every", str(every)], ros_env)
    try:
        client, result, answers = _client(commands, tmp_path, ros_env, rate=50.0)
    finally:
        out, err = _stop_rig(rig)
    assert rig.returncode == 130, err[-3000:]
    n = len(commands)
    assert f"{n} commands, {n - 2} answered, 1 not converged, 1 rejected" in out, out
    assert result["sent"] == n and result["answered"] == n and result["lost"] == 0, result
    assert result["answered_twice"] == 0 and result["out_of_order"] == 0, result

    plant = [a for a in answers if a["topic"] == "plant"]
    assert len(plant) == n
    names = list(plant_names(model))
    statuses = []
    for a in plant:
        assert a["name"] == names and a["frame_id"] == "vehicle" and a["velocity"] == [] and a["effort"] == []
        assert all(math.isfinite(v) for v in a["position"])
        statuses.append(int(a["position"][0]))
    expected = [SOLVED] * n
    expected[5], expected[9] = REJECTED, NOT_CONVERGED
    assert statuses == expected
    held = plant[9]["position"][1:]
    assert held == plant[8]["position"][1:]  # not converged: the last solved answer's values
    # every wheel's pose and channels (a REP-103 quaternion of unit length, the centre in m)
    for k, w in enumerate(model.wheels):
        p = dict(zip(names, plant[0]["position"]))
        pre = model.channel_prefix(w)
        assert abs(math.sqrt(sum(p[pre + q] ** 2 for q in ("qx", "qy", "qz", "qw"))) - 1.0) < 1e-12
        assert p[pre + "y_m"] == pytest.approx(model.hardpoints[w.centre][1] * 1e-3, abs=0.03)
        assert abs(p[pre + "dZ_m"]) < 0.1 and abs(p[pre + "dToe_rad"]) < 0.05

    # the full answers: answers 0, N, 2N, ... (index = commands answered before, refusals not counted)
    stamps = [a["stamp_ns"] for a in plant]
    index, full_stamps = 0, []
    for k, s in enumerate(statuses):
        if s == REJECTED:
            continue
        if index % every == 0:
            full_stamps.append(stamps[k])
        index += 1
    status_msgs = [a for a in answers if a["topic"] == "status"]
    step_status = [a["stamp_ns"] for a in status_msgs if a["name"] == "virtual_kc/step"]
    assert step_status == full_stamps
    refused = [a for a in status_msgs if a["name"] == "virtual_kc/command"]
    assert [a["stamp_ns"] for a in refused] == [stamps[5]] and "unknown input" in refused[0]["message"]
    rows = read_csv(run_dir / "results.csv")
    assert [int(r["step"]) for r in rows] == list(range(0, index, every))

    # the run's recording: every command and every plant answer
    assert is_finished(mcap_path_of(run_dir))
    counts = Counter(m.topic for m in iter_messages(run_dir / "bag"))
    assert counts[f"{NS}/command"] == n and counts[f"{NS}/plant"] == n
    first_wheel = f"{NS}/{model.wheels[0].name}/wheel/pose" if model.is_axle else f"{NS}/wheel/pose"
    assert counts[first_wheel] == len([s for s in full_stamps if statuses[stamps.index(s)] == SOLVED])
    meta = dict(read_metadata(run_dir / "bag"))["virtual_kc"]
    assert meta["profile"] == "plant" and meta["full_every"] == str(every)
    # the histories: the plant topic keeps LIVE_DEPTH answers, the full answers' topics LIVE_DEPTH / N
    # of theirs (1 s of each at 1 kHz; the rig's memory flat after 1 s, benchmarks/plant.py)
    from virtual_kc.sinks.ros_topics import LIVE_DEPTH
    depth = {m.topic: m.qos.get("depth") for m in iter_messages(run_dir / "bag")}
    assert depth[f"{NS}/plant"] == LIVE_DEPTH and depth[first_wheel] == LIVE_DEPTH // every, depth

    # offline: the full answer of every command, the plant answers bit for bit
    rebuilt = tmp_path / "rebuilt"
    rc = cli.main(["run", "--commands", str(run_dir), "--out", str(rebuilt)])
    assert rc == 0
    check = json.loads((rebuilt / "commands.json").read_text())
    assert check["commands"] == n and check["plant_compared"] == n and check["plant_differ"] == 0, check
    assert (check["answered"], check["not_converged"], check["rejected"]) == (n - 2, 1, 1)
    again = [m for m in iter_messages(rebuilt / "bag", topics=[f"{NS}/plant"])]
    live = [m for m in iter_messages(run_dir / "bag", topics=[f"{NS}/plant"])]
    assert [m.data for m in again] == [m.data for m in live]
    from virtual_kc.sinks.plant import decode_plant
    assert [decode_plant(m.data)[2].tolist() for m in again] == [a["position"] for a in plant]  # what the client got
    full_rows = read_csv(rebuilt / "results.csv")
    assert [int(r["step"]) for r in full_rows] == list(range(index))
    for r in rows:  # the live full answers are the rebuilt ones of the same commands
        r2 = full_rows[int(r["step"])]
        assert {k: v for k, v in r.items() if k != "solve_ms"} == {k: v for k, v in r2.items() if k != "solve_ms"}
    counts2 = Counter(m.topic for m in iter_messages(rebuilt / "bag"))
    assert counts2[f"{NS}/status"] == n - 1 and counts2[first_wheel] == n - 2 and counts2[f"{NS}/command"] == n


def test_run_commands_refuses_a_folder_without_a_session(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    rc = cli.main(["run", "--commands", str(tmp_path / "empty"), "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "empty" in err and "model.yaml" in err


def test_profile_plant_needs_live_and_full_every_at_least_one(ros_env):
    for args, words in ((["--sequence", "lateral.yaml", "--profile", "plant"], "give --live too"),
                        (["--live", "--profile", "plant", "--full-every", "0"], "--full-every must be >= 1")):
        p = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", *args], env=ros_env, capture_output=True,
                           text=True, timeout=120)
        assert p.returncode == 2 and words in p.stderr, (p.returncode, p.stderr[-2000:])
