"""Whole runs as a user starts them: ``rig --sequence lateral.yaml`` and ``virtual-kc run`` (offline).

Each run is a fresh process (interpreter start, imports, model and sequence loading, every step,
MCAP and Rerun writing, report, exit). It is measured by a small wrapper process
(``python -m benchmarks.e2e --measure -- CMD ...``) so that ``RUSAGE_CHILDREN`` there sees exactly
one child: wall time is ``time.perf_counter`` around ``subprocess.run``, peak RSS is
``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` after it. The wrapper's own start-up is outside
the measured interval.

A run that is not possible yet (the rig node, the sequence runner or the sequence missing, or the
node still a stub) is reported as ``available: false`` with the reason; it is never faked.
"""
from __future__ import annotations

import functools
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SEQUENCE = "lateral.yaml"
TIMEOUT_S = 300


def _exe(name):
    p = Path(sys.executable).parent / name
    return str(p) if p.exists() else shutil.which(name)


def _env():
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(102 + os.getpid() % 100))  # away from the tests' 1..101
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


@functools.lru_cache(maxsize=None)
def _help_cached(cmd: tuple):
    try:
        p = subprocess.run(list(cmd) + ["--help"], capture_output=True, text=True, timeout=60, env=_env(), cwd=REPO)
        return p.returncode, p.stdout + p.stderr
    except (OSError, subprocess.TimeoutExpired) as e:
        return -1, repr(e)


def _help(cmd):
    return _help_cached(tuple(cmd))


def _missing(paths):
    return [p for p in paths if not (REPO / p).exists()]


def rig_command(out_dir):
    """(argv, reason): the rig command, or None and why it is not available yet."""
    miss = _missing(["virtual_kc/ros/rig.py", "virtual_kc/apps/run.py", f"test_sequences/{SEQUENCE}"])
    if miss:
        return None, "not available yet: " + ", ".join(miss) + " missing from the source tree"
    exe = _exe("rig")
    if exe is None:
        return None, "not available yet: the rig executable is not installed (make venv)"
    rc, text = _help([exe])
    if rc != 0:
        return None, f"not available yet: rig --help exits {rc}"
    cmd = [exe, "--sequence", SEQUENCE]
    if "--out" in text:
        cmd += ["--out", str(out_dir)]
    if "--force" in text:
        cmd += ["--force"]
    return cmd, None


def offline_command(out_dir):
    """(argv, reason) for ``virtual-kc run`` on the same sequence (no ROS)."""
    miss = _missing(["virtual_kc/cli.py", "virtual_kc/apps/run.py", f"test_sequences/{SEQUENCE}"])
    if miss:
        return None, "not available yet: " + ", ".join(miss) + " missing from the source tree"
    exe = _exe("virtual-kc")
    if exe is None:
        return None, "not available yet: the virtual-kc executable is not installed (make venv)"
    rc, text = _help([exe, "run"])
    if rc != 0:
        return None, f"not available yet: virtual-kc run --help exits {rc}"
    cmd = [exe, "run"]
    cmd += ["--sequence", SEQUENCE] if "--sequence" in text else [SEQUENCE]
    if "--out" in text:
        cmd += ["--out", str(out_dir)]
    if "--force" in text:
        cmd += ["--force"]
    return cmd, None


def _tree_rss_kb(root: int) -> tuple[int, int]:
    """(summed VmRSS in kB, number of processes) of ``root`` and its descendants, from /proc."""
    children, rss = {}, {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            kb = 0
            for line in (d / "status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    kb = int(line.split()[1])
                    break
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(d.name))
        rss[int(d.name)] = kb
    total, n, todo = 0, 0, [root]
    while todo:
        pid = todo.pop()
        total += rss.get(pid, 0)
        n += pid in rss
        todo += children.get(pid, [])
    return total, n


def _measure(cmd):
    """Run inside the wrapper process: one child, its wall time and peak RSS (ru_maxrss: the
    largest single process of its tree), and the peak of the tree's summed RSS (the rig and its
    side process; sampled every 20 ms; pages they share are counted in each)."""
    import resource
    import threading
    import time
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(), cwd=REPO)
    peak = {"kb": 0, "procs": 0}
    done = threading.Event()

    def sample():
        while not done.wait(0.02):
            kb, n = _tree_rss_kb(p.pid)
            if kb > peak["kb"]:
                peak.update(kb=kb, procs=n)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    try:
        out, err = p.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
    wall = time.perf_counter() - t0
    done.set()
    sampler.join()
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"rc": p.returncode, "wall_s": wall, "peak_rss_mb": ru.ru_maxrss / 1024.0,
            "peak_tree_rss_mb": peak["kb"] / 1024.0, "tree_processes_at_peak": peak["procs"],
            "user_s": ru.ru_utime, "sys_s": ru.ru_stime,
            "stdout_tail": out[-1500:], "stderr_tail": err[-1500:]}


def _run_measured(cmd, env=None):
    """``env``: the wrapper's (and so the run's) environment, default this process's."""
    w = subprocess.run([sys.executable, "-m", "benchmarks.e2e", "--measure", "--", *cmd],
                       capture_output=True, text=True, timeout=TIMEOUT_S + 30, cwd=REPO, env=env)
    if w.returncode != 0:
        return {"rc": None, "error": "measuring wrapper failed: " + w.stderr[-800:]}
    return json.loads(w.stdout.strip().splitlines()[-1])


def _find_summary(out_dir: Path):
    hits = sorted(out_dir.rglob("summary.json"))
    return hits[0] if hits else None


TIMING_KEY = re.compile(r"tim|duration|elapsed|profile|_ms$|_s$", re.I)


def _timings(summary):
    """The parts of summary.json that say where the time went (whatever the run reports)."""
    found = {}
    if not isinstance(summary, dict):
        return found

    def num(v):
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    def walk(d, prefix):
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict) and TIMING_KEY.search(str(k)):
                found[key] = v
            elif isinstance(v, dict):
                walk(v, key + ".")
            elif num(v) and TIMING_KEY.search(str(k)):
                found[key] = v
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                # per-step records: report the sum of each timing field
                keys = {kk for x in v for kk, vv in x.items() if num(vv) and TIMING_KEY.search(str(kk))}
                for kk in sorted(keys):
                    found[f"{key}[].{kk} (sum)"] = float(sum(x.get(kk, 0.0) for x in v if num(x.get(kk))))
    walk(summary, "")
    return found


TIMELINE_LINE = re.compile(r"timeline \(s since the process started\): (.*)$", re.M)


def _rig_timeline(make_cmd, out) -> dict | None:
    """{phase: seconds since the process started} from one ``rig --debug`` run (not timed)."""
    cmd, _ = make_cmd(out)
    p = subprocess.run(cmd + ["--debug"], capture_output=True, text=True, timeout=TIMEOUT_S, env=_env(), cwd=REPO)
    m = TIMELINE_LINE.search(p.stderr)
    if p.returncode != 0 or m is None:
        return None
    out = {}
    for part in m.group(1).split(", "):
        name, _, value = part.rpartition(" ")
        try:
            out[name] = float(value)
        except ValueError:
            return None
    return out


def run_case(name, make_cmd, repeats) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix=f"vkc_bench_{name}_"))
    try:
        cmd, why = make_cmd(tmp / "probe")
        if cmd is None:
            return {"available": False, "reason": why}
        runs = []
        for i in range(repeats):
            out = tmp / f"run{i}"
            cmd, _ = make_cmd(out)
            r = _run_measured(cmd)
            r["command"] = " ".join(Path(cmd[0]).name if j == 0 else c for j, c in enumerate(cmd))
            s = _find_summary(out if out.exists() else tmp)
            if s is not None:
                try:
                    summary = json.loads(s.read_text())
                    r["summary_timings"] = _timings(summary)
                    r["summary_steps"] = summary.get("steps") if isinstance(summary, dict) else None
                except (OSError, ValueError) as e:
                    r["summary_error"] = repr(e)
            else:
                r["summary_timings"] = None
            r["files"] = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())[:40] \
                if out.exists() else []
            runs.append(r)
            if r.get("rc") != 0:
                break
        ok = [r for r in runs if r.get("rc") == 0]
        rec = {"available": True, "sequence": SEQUENCE, "runs": runs, "succeeded": len(ok) == len(runs)}
        if not ok:
            tail = (runs[-1].get("stderr_tail") or runs[-1].get("error") or "").strip().splitlines()
            rec["reason"] = f"the run failed (exit {runs[-1].get('rc')}): " + (tail[-1] if tail else "no output")
            if "not implemented" in " ".join(tail):
                rec.update(available=False, reason="not available yet: " + tail[-1])
            return rec
        if name == "rig":  # one more run, with --debug: the rig prints when each phase ended
            rec["timeline_s"] = _rig_timeline(make_cmd, tmp / "timeline")
        rec["wall_s_median"] = statistics.median(r["wall_s"] for r in ok)
        rec["wall_s_min"] = min(r["wall_s"] for r in ok)
        rec["peak_rss_mb_max"] = max(r["peak_rss_mb"] for r in ok)
        rec["peak_tree_rss_mb_max"] = max(r.get("peak_tree_rss_mb", 0.0) for r in ok)
        rec["cpu_s_median"] = statistics.median(r["user_s"] + r["sys_s"] for r in ok)
        rec["summary_timings"] = ok[0].get("summary_timings")
        return rec
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# What the rig's main process imports, in that order, and what its side process imports (while the
# main one works: virtual_kc.sinks.side_process)
IMPORTS = ("numpy", "yaml", "numba", "virtual_kc", "virtual_kc.apps.run", "rclpy", "mcap", "virtual_kc.sinks.mcap_sink",
           "virtual_kc.ros.rig")
SIDE_IMPORTS = ("numpy", "virtual_kc.sinks.rerun_sink", "virtual_kc.report.run_report", "matplotlib.figure",
                "matplotlib.backends.backend_agg")
_IMPORT_SCRIPT = """
import importlib, json, sys, time
out = {}
for name in sys.argv[1:]:
    t0 = time.perf_counter()
    try:
        importlib.import_module(name)
        out[name] = time.perf_counter() - t0
    except Exception as e:
        out[name] = repr(e)
print(json.dumps(out))
"""


def where_time_goes(offline_cmd_fn) -> dict:
    """Fresh-process references that tell apart the parts of a whole run (summary.json reports only
    the solver): interpreter start, cumulative import cost of what a run loads (in that order), and
    an offline run without MCAP, Rerun and plots."""
    out = {}
    r = _run_measured([sys.executable, "-c", "pass"])
    out["python_start_s"] = r.get("wall_s")
    for key, names in (("import", IMPORTS), ("side_import", SIDE_IMPORTS)):
        p = subprocess.run([sys.executable, "-c", _IMPORT_SCRIPT, *names], capture_output=True, text=True,
                           timeout=120, env=_env(), cwd=REPO)
        try:
            out[f"{key}_s"] = json.loads(p.stdout.strip().splitlines()[-1])
            out[f"{key}_total_s"] = sum(v for v in out[f"{key}_s"].values() if isinstance(v, float))
        except (ValueError, IndexError):
            out[f"{key}_s"] = {"error": p.stderr[-500:]}
    tmp = Path(tempfile.mkdtemp(prefix="vkc_bench_bare_"))
    try:
        cmd, why = offline_cmd_fn(tmp / "run")
        if cmd is not None:
            _, text = _help([cmd[0], "run"])
            extra = [f for f in ("--no-mcap", "--no-rerun", "--no-plots") if f in text]
            r = _run_measured(cmd + extra)
            out["offline_without"] = extra
            out["offline_bare_wall_s"] = r.get("wall_s") if r.get("rc") == 0 else None
            out["offline_bare_peak_rss_mb"] = r.get("peak_rss_mb") if r.get("rc") == 0 else None
        else:
            out["offline_bare_wall_s"] = None
            out["reason"] = why
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def e2e(plan) -> dict:
    if not plan.e2e:
        why = "skipped in --smoke mode (the full run measures it)"
        return {"rig": {"available": False, "skipped": True, "reason": why},
                "offline": {"available": False, "skipped": True, "reason": why},
                "parts": {"skipped": True, "reason": why}}
    out = {"rig": run_case("rig", rig_command, plan.e2e_repeats),
           "offline": run_case("offline", offline_command, plan.e2e_repeats)}
    out["parts"] = where_time_goes(offline_command)
    for k in ("rig", "offline"):
        r = out[k]
        st = (r.get("summary_timings") or {}).get("solver.total_solve_ms")
        if r.get("succeeded") and st is not None:
            r["solver_s"] = st / 1e3
            r["outside_solver_s"] = r["wall_s_median"] - st / 1e3
    return out


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--measure" and sys.argv[2] == "--":
        print(json.dumps(_measure(sys.argv[3:])))
        sys.exit(0)
    print("usage: python -m benchmarks.e2e --measure -- CMD ...", file=sys.stderr)
    sys.exit(2)
