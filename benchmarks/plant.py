"""The live rig's profiles at simulator rates (issue #31): ``rig --live --profile plant`` and
``rig --live`` (the full profile), rig and bench client on this host.

The plant profile answers every command with one compact message on ``plant`` (and the full answer
every ``--full-every`` = 10th command); its client is ``examples/plant_client.py``, which measures
the time from publishing a command to receiving its plant answer. The full profile is measured as
benchmarks/live.py measures it (``examples/live_client.py``, latency to ``wheel/pose``).

Plan (full): the plant profile at 1 kHz for :data:`N_MAIN` commands (the targets: none lost, none
twice, in order; median <= 1 ms, p99 <= 3 ms; the rig's RSS flat), then a ladder of rates per
profile (:data:`PLANT_LADDER_HZ`, :data:`FULL_LADDER_HZ`, :data:`N_LADDER` commands or :data:`LADDER_S`
of them each) for the
highest rate with p99 <= :data:`P99_LIMIT_MS` and nothing lost; a rung that falls behind (lost, or
a median over 100 ms) ends its ladder. The load average at the start of each stream is recorded
with it: the host is shared, and the figures move with what else runs.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from .live import CLIENT as FULL_CLIENT
from .live import RSS_FLAT_MB, bench_env, one_rate, stream_text

REPO = Path(__file__).resolve().parent.parent
PLANT_CLIENT = REPO / "examples" / "plant_client.py"
P99_LIMIT_MS = 3.0
N_MAIN = 10_000
N_LADDER = 2000
PLANT_LADDER_HZ = (100, 200, 300, 500, 700, 1000, 1300, 1600, 2000)
FULL_LADDER_HZ = (25, 50, 100, 200, 300, 400, 500)
LADDER_S = 20.0  # a rung: N_LADDER commands, or this many seconds of them at a low rate
BEHIND_MEDIAN_MS = 100.0
PLANT_ARGS = ("--profile", "plant")


def _ok(r: dict) -> bool:
    lat = r.get("latency_ms") or {}
    return (not r.get("error") and r.get("lost") == 0 and r.get("answered_twice") == 0
            and r.get("out_of_order") == 0 and (lat.get("p99") or 1e9) <= P99_LIMIT_MS)


def _behind(r: dict) -> bool:
    lat = r.get("latency_ms") or {}
    return bool(r.get("error")) or (r.get("lost") or 0) > 0 or (lat.get("median") or 0.0) > BEHIND_MEDIAN_MS


def _ladder(rates, tmp, env, rig_args, client) -> tuple:
    out, best = {}, None
    for rate in rates:
        r = one_rate(float(rate), min(N_LADDER, int(LADDER_S * rate)), tmp, env, rig_args=rig_args, client=client)
        out[str(rate)] = r
        if _ok(r):
            best = rate
        elif _behind(r):
            break
    return out, best


def in_process_cost(n: int = 3000, model_name: str = "double_wishbone.yaml") -> dict:
    """CPU per command of the plant answer in one thread (``time.thread_time``, no ROS: the
    command's CDR read, parsed, solved warm-started, checked, its plant message packed), and per
    full answer (its StepRecord and every topic's CDR); the bench client's commands, after
    :data:`WARM` of them. Less sensitive to the host's load than latencies, not free of it."""
    import math
    import time

    from virtual_kc import load_model
    from virtual_kc.kc.plant import PlantSolver
    from virtual_kc.sinks import ros_messages as rm
    from virtual_kc.sinks.cdr import decode_joint_state
    from virtual_kc.sinks.plant import PlantPacker
    from virtual_kc.sinks.ros_topics import CommandClock
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    model = load_model(model_name)
    plant = PlantSolver(model)
    packer = PlantPacker(plant.names)
    ctx = rm.PublishContext(clock=CommandClock(), geometry_period_ns=0)
    layout = rm.layout_of_model(model)
    cmds = []
    for k in range(n):
        t = k / 1000.0
        msg = JointState(name=["input/Fz_N", "input/Fy_N", "input/rack_m"],
                         position=[4709.0, 4000.0 * math.sin(math.pi * t), 0.005 * math.sin(0.5 * math.pi * t)])
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1_800_000_000, k
        cmds.append(serialize_message(msg))
    plant_s, full_s = [], []
    for k, data in enumerate(cmds):
        t0 = time.thread_time()
        sec, nanosec, names, values = decode_joint_state(data)
        inputs = plant.parse(names, values)
        index = plant.index
        _, res = plant.solve(inputs)
        packer.pack(sec * 1_000_000_000 + nanosec, plant.values)
        t1 = time.thread_time()
        if k % 10 == 0:
            ctx.clock.set(index, sec * 1_000_000_000 + nanosec)
            ctx.serialized_for(plant.record(index, inputs, res), n_steps=0, **layout)
            full_s.append(time.thread_time() - t1)
        plant_s.append(t1 - t0)
    warm = WARM
    p, f = sorted(plant_s[warm:]), sorted(full_s[warm // 10:])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {"commands": n - warm, "plant_cpu_ms_median": 1e3 * p[len(p) // 2], "plant_cpu_ms_mean": 1e3 * sum(p) / len(p),
            "full_answer_cpu_ms_median": 1e3 * f[len(f) // 2], "full_answer_cpu_ms_mean": 1e3 * sum(f) / len(f),
            "load_average": load}


WARM = 500


def plant(plan) -> dict:
    smoke = plan.smoke
    tmp = Path(tempfile.mkdtemp(prefix="vkc_bench_plant_"))
    env = bench_env()
    out = {"p99_limit_ms": P99_LIMIT_MS, "rss_flat_mb": RSS_FLAT_MB, "cpus": os.cpu_count()}
    try:
        if smoke:
            out["main"] = one_rate(100.0, 200, tmp, env, rig_args=PLANT_ARGS, client=PLANT_CLIENT)
            return out
        out["in_process"] = in_process_cost()
        out["main"] = one_rate(1000.0, N_MAIN, tmp, env, rig_args=PLANT_ARGS, client=PLANT_CLIENT)
        out["plant_ladder"], out["plant_highest_hz"] = _ladder(PLANT_LADDER_HZ, tmp, env, PLANT_ARGS, PLANT_CLIENT)
        out["full_ladder"], out["full_highest_hz"] = _ladder(FULL_LADDER_HZ, tmp, env, (), FULL_CLIENT)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def _stream(r: dict) -> str:
    return f"FAILED ({r['error']})" if r.get("error") else stream_text(r)


def text_lines(res) -> list:
    L = []
    c = res.get("in_process")
    if c:
        L.append(f"plant profile in one thread (no ROS, {c['commands']:,} commands): the plant answer "
                 f"{c['plant_cpu_ms_median']:.3f} ms of CPU a command (median; mean {c['plant_cpu_ms_mean']:.3f}), "
                 f"a full answer {c['full_answer_cpu_ms_median']:.2f} ms (mean {c['full_answer_cpu_ms_mean']:.2f}); "
                 f"load average {c.get('load_average') or float('nan'):.1f}")
    m = res.get("main")
    if m:
        L.append(f"plant profile {m.get('rate_hz', 0):g} Hz, " + _stream(m))
    for key, name in (("plant_ladder", "plant profile"), ("full_ladder", "full profile")):
        ladder = res.get(key) or {}
        if not ladder:
            continue
        L.append(f"{name} ladder ({N_LADDER:,} commands or {LADDER_S:g} s each): " + ", ".join(
            f"{rate} Hz median {(r.get('latency_ms') or {}).get('median', float('nan')):.2f} / p99 "
            f"{(r.get('latency_ms') or {}).get('p99', float('nan')):.2f} ms, lost {r.get('lost')}"
            + ("" if _ok(r) else " (over)") for rate, r in ladder.items()))
        best = res.get(key.split("_")[0] + "_highest_hz")
        L.append(f"{name}: highest rate with p99 <= {res['p99_limit_ms']:g} ms and nothing lost: "
                 f"{best if best else 'none of the ladder'} Hz")
    return L


def targets(res, add) -> None:
    """Issue #31's 1 kHz targets of the plant profile, for report.targets."""
    k = res.get("main") or {}
    if k.get("error") or not k.get("latency_ms") or k.get("rate_hz") != 1000.0:
        add("plant profile 1 kHz", "nothing lost; median <= 1 ms, p99 <= 3 ms; RSS flat", None, None,
            note=k.get("error") or "1 kHz not in this plan (smoke)")
        return
    lat = k["latency_ms"]
    lossless = k["lost"] == 0 and k["answered_twice"] == 0 and k["out_of_order"] == 0
    add("plant profile 1 kHz: nothing lost, none twice, in order", "0 / 0 / 0", k["lost"], lossless, unit="lost",
        note=f"{k['sent']} commands; {k['answered_twice']} twice, {k['out_of_order']} out of order")
    add("plant profile 1 kHz: latency median", "<= 1 ms", lat["median"], lat["median"] <= 1.0)
    add("plant profile 1 kHz: latency p99", "<= 3 ms", lat["p99"], lat["p99"] <= 3.0)
    g = k.get("rss_growth_mb")
    add("plant profile 1 kHz: RSS flat", f"<= {RSS_FLAT_MB:g} MB growth", g,
        None if g is None else abs(g) <= RSS_FLAT_MB, unit="MB")


__all__ = ["plant", "text_lines", "targets", "P99_LIMIT_MS", "PLANT_LADDER_HZ", "FULL_LADDER_HZ"]
