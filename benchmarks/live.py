"""The live rig (issue #17): per-command latency, loss and memory of ``rig --live``.

The rig (``rig --live --no-mcap`` is not used: every default output is on) and the example
client ``examples/live_client.py`` run as two processes on this host, in a ROS domain of their
own. The client sends the sinusoidal lateral force and rack travel at a fixed rate and measures,
per command, the time from publishing it to receiving its ``wheel/pose``. For each rate it
reports the latency median, p90, p99 and max, commands lost, answered twice and out of order, and
the rig's resident memory (VmRSS, sampled every 0.25 s) at the start and the end of the stream,
and its growth once the topics' histories (the last 1,000 answers) are full: "flat" within
:data:`RSS_FLAT_MB`.

Rates: 100 Hz and 1 kHz (10,000 commands each in the full plan), then the ladder
:data:`LADDER_HZ` (2,000 commands each, at most :data:`LADDER_S` of them) for the highest rate at which p99 stays under
:data:`P99_LIMIT_MS`: every rung runs until one falls behind (a command lost or a median over
:data:`BEHIND_MEDIAN_MS`), since a slow rung can be over the limit while a faster one is not.
Timing on a shared machine is noisy: the load average at the start of each rate is recorded
with it, and where each rung's time went (``phases_s``: the rig's start, the client process, the
rig's exit after SIGINT; a rig killed because it did not exit within :data:`RIG_EXIT_S` is
marked and named in the text).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CLIENT = REPO / "examples" / "live_client.py"
P99_LIMIT_MS = 5.0
LADDER_HZ = (25, 50, 100, 200, 300, 500, 700, 1000)
LADDER_S = 20.0  # each rung: 2,000 commands, or this many seconds of them at a low rate
RSS_FLAT_MB = 10.0
RIG_EXIT_S = 60.0  # the rig must exit this soon after SIGINT, else it is killed (and that reported)
SLOW_EXIT_S = 5.0  # a rig exit slower than this is named in the text
FLOOR_LEVELS = ("echo", "pose", "channels")  # benchmarks/live_floor.py, at 1 kHz


def _env() -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 50)  # away from the tests' 1..101
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        return None
    return None


def _one_rate(rate: float, count: int, tmp: Path, env: dict, floor: str | None = None,
              rig_args=(), client: Path = CLIENT) -> dict:
    """One stream of ``count`` commands at ``rate`` to ``rig --live`` (or, with ``floor``, to the
    reduced rig of benchmarks/live_floor.py at that level); ``rig_args``: more options of the rig
    (``--profile plant``), ``client``: the bench client (benchmarks/plant.py: plant_client.py)."""
    run_dir = tmp / f"live_{int(rate)}"
    # where a rung's time goes (s): the rig's start to "ready", the client process (start, send,
    # wait for the last answers, exit), the rig's exit after SIGINT (killed after 60 s)
    phases: dict = {}
    t_spawn = time.monotonic()
    argv = (["-m", "benchmarks.live_floor", "--level", floor] if floor else
            ["-m", "virtual_kc.ros.rig", "--live", "--out", str(run_dir), "--force", *rig_args])
    rig = subprocess.Popen([sys.executable, *argv], env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, cwd=REPO)
    samples: list = []
    stop = threading.Event()
    try:
        line = rig.stdout.readline()
        if "ready" not in line:
            return {"rate_hz": rate, "error": f"rig did not start: {line.strip()} {rig.stderr.read()[-500:]}"}
        phases["rig_start"] = time.monotonic() - t_spawn

        def sample():
            while not stop.is_set():
                v = _rss_mb(rig.pid)
                if v is not None:
                    samples.append((time.monotonic(), v))
                stop.wait(0.25)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
        t0 = time.monotonic()
        c = subprocess.run([sys.executable, str(client), "--rate", str(rate), "--count", str(count),
                            "--timeout", "30"], env=env, capture_output=True, text=True,
                           timeout=count / rate + 120, cwd=REPO)
        t1 = time.monotonic()
        phases["client"] = t1 - t0
        stop.set()
        sampler.join(timeout=2)
        try:
            res = json.loads(c.stdout.strip().splitlines()[-1])
        except (IndexError, ValueError):
            return {"rate_hz": rate, "error": "client: " + (c.stderr or c.stdout)[-500:]}
        stream = [v for t, v in samples if t0 <= t <= t1]
        res.update(commands=count, load_average=load, phases_s=phases,
                   rss_start_mb=stream[0] if stream else None,
                   rss_end_mb=stream[-1] if stream else None, rss_max_mb=max(stream) if stream else None)
        # the growth once the topics' histories are full (keep last LIVE_DEPTH answers, reached
        # LIVE_DEPTH / rate s into the stream), to the end
        from virtual_kc.sinks.ros_topics import LIVE_DEPTH

        full = [v for t, v in samples if t0 + LIVE_DEPTH / rate + 1.0 <= t <= t1]
        if len(full) >= 2:
            res["rss_growth_mb"] = full[-1] - full[0]
            res["rss_growth_kb_per_command"] = 1024.0 * res["rss_growth_mb"] / max(1, count - LIVE_DEPTH)
        return res
    finally:
        stop.set()
        if rig.poll() is None:
            t_stop = time.monotonic()
            rig.send_signal(signal.SIGINT)
            try:
                rig.communicate(timeout=RIG_EXIT_S)
            except subprocess.TimeoutExpired:
                rig.kill()
                rig.communicate(timeout=10)
                phases["rig_killed"] = True
            phases["rig_exit"] = time.monotonic() - t_stop
        shutil.rmtree(run_dir, ignore_errors=True)


def _ok(r: dict, limit_ms: float) -> bool:
    lat = r.get("latency_ms") or {}
    return (not r.get("error") and r.get("lost") == 0 and r.get("answered_twice") == 0
            and r.get("out_of_order") == 0 and (lat.get("p99") or 1e9) < limit_ms)


BEHIND_MEDIAN_MS = 100.0  # a rung whose median latency passes this has fallen behind its commands


def _behind(r: dict) -> bool:
    """The rig did not keep up at this rate: commands lost, or answers queued."""
    lat = r.get("latency_ms") or {}
    return bool(r.get("error")) or (r.get("lost") or 0) > 0 or (lat.get("median") or 0.0) > BEHIND_MEDIAN_MS


def live(plan) -> dict:
    smoke = plan.smoke
    n_main = 200 if smoke else 10_000
    n_ladder = 0 if smoke else 2000
    tmp = Path(tempfile.mkdtemp(prefix="vkc_bench_live_"))
    env = _env()
    out = {"p99_limit_ms": P99_LIMIT_MS, "rss_flat_mb": RSS_FLAT_MB, "rates": {}, "ladder": {}}
    try:
        for rate in ((100.0,) if smoke else (100.0, 1000.0)):
            out["rates"][str(int(rate))] = _one_rate(rate, n_main, tmp, env)
        best = None
        for rate in (LADDER_HZ if n_ladder else ()):
            r = _one_rate(float(rate), min(n_ladder, int(LADDER_S * rate)), tmp, env)
            out["ladder"][str(rate)] = r
            if _ok(r, P99_LIMIT_MS):
                best = rate
            elif _behind(r):  # a faster rung only falls further behind
                break
            # else on: the latency is not monotonic in the rate (a rig idle between commands
            # wakes up with cold caches, docs/live_rig.md), so a slow rung over the limit does
            # not say that a faster one is
        out["highest_rate_p99_under_limit_hz"] = best
        # the reduced rigs (benchmarks/live_floor.py) at 1 kHz: what the answer path costs when
        # the rig does only part of its work (docs/live_rig.md "What 1 kHz needs")
        floor_rate, n_floor = (100.0, 200) if smoke else (1000.0, n_main)
        out["floor"] = {level: _one_rate(floor_rate, n_floor, tmp, env, floor=level)
                        for level in (("pose",) if smoke else FLOOR_LEVELS)}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def stream_text(r: dict) -> str:
    """The figures of one stream ``r`` (:func:`one_rate`'s result, without an error): commands (and
    full answers, for the plant client), latency, loss, order, the rig's RSS, the load average.
    benchmarks/plant.py prints its streams with it too."""
    lat = r["latency_ms"]
    rss = ""
    if r.get("rss_growth_mb") is not None:
        flat = "flat" if abs(r["rss_growth_mb"]) <= RSS_FLAT_MB else "GROWS"
        rss = (f"; rig RSS {r['rss_start_mb']:.0f} -> {r['rss_end_mb']:.0f} MB, "
               f"{r['rss_growth_mb']:+.1f} MB once the histories are full ({flat})")
    full = f", {r['full_answers']} full answers" if "full_answers" in r else ""
    return (f"{r['sent']} commands{full}: latency median {lat['median']:.2f} ms, p90 {lat['p90']:.2f}, "
            f"p99 {lat['p99']:.2f}, max {lat['max']:.1f}; lost {r['lost']}, twice {r['answered_twice']}, "
            f"out of order {r['out_of_order']}{rss}; load average {r.get('load_average') or float('nan'):.1f}")


def _line(rate: str, r: dict) -> str:
    if r.get("error"):
        return f"live rig {rate} Hz: FAILED ({r['error']})"
    return f"live rig {rate} Hz, {stream_text(r)}{_slow_exit(r)}"


def _slow_exit(r: dict) -> str:
    """A note when the rig was slow to exit after SIGINT (or was killed), else ""."""
    ph = r.get("phases_s") or {}
    if ph.get("rig_killed"):
        return f"; the rig did not exit within {RIG_EXIT_S:g} s of SIGINT (killed)"
    if (ph.get("rig_exit") or 0.0) > SLOW_EXIT_S:
        return f"; the rig took {ph['rig_exit']:.1f} s to exit"
    return ""


def text_lines(res) -> list:
    L = [_line(rate, r) for rate, r in (res.get("rates") or {}).items()]
    ladder = res.get("ladder") or {}
    if ladder:
        L.append("live rig ladder (2,000 commands or 20 s each): " + ", ".join(
            f"{rate} Hz p99 {(r.get('latency_ms') or {}).get('p99', float('nan')):.1f} ms"
            + ("" if _ok(r, res['p99_limit_ms']) else " (over)") + _slow_exit(r)
            for rate, r in ladder.items()))
        L.append(f"live rig: highest rate with p99 < {res['p99_limit_ms']:g} ms and nothing lost: "
                 f"{res.get('highest_rate_p99_under_limit_hz') or 'none of the ladder'} Hz")
    for level, r in (res.get("floor") or {}).items():
        if r.get("error"):
            L.append(f"reduced rig '{level}': FAILED ({r['error']})")
            continue
        lat = r["latency_ms"]
        L.append(f"reduced rig '{level}' (benchmarks/live_floor.py) {r.get('rate_hz', 0):g} Hz, {r['sent']} commands: "
                 f"latency median {lat['median']:.2f} ms, p99 {lat['p99']:.2f}, max {lat['max']:.1f}; "
                 f"lost {r['lost']}{_slow_exit(r)}")
    return L


#: One stream to a live rig (benchmarks/plant.py measures the profiles with it).
one_rate = _one_rate
bench_env = _env

__all__ = ["live", "text_lines", "one_rate", "bench_env", "P99_LIMIT_MS", "LADDER_HZ", "FLOOR_LEVELS"]
