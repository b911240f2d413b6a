"""The benchmark harness works: ``python -m benchmarks --smoke`` runs every section, writes the JSON
and the fast solver agrees with the paper's algorithm (benchmarks/baseline.py).

No timing is asserted here (or anywhere in the tests): figures depend on the machine and its load.
"""
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SECTIONS = ("machine", "solver", "limits", "paper_cases", "sweep", "sensitivity", "scaling", "batch", "axle", "e2e",
            "first_run", "study", "agreement", "targets")


def test_smoke_run_writes_every_section_and_solvers_agree(tmp_path):
    out = tmp_path / "results.json"
    p = subprocess.run([sys.executable, "-m", "benchmarks", "--smoke", "--out", str(out)], cwd=REPO,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, f"exit {p.returncode}\nstdout:\n{p.stdout[-3000:]}\nstderr:\n{p.stderr[-3000:]}"
    res = json.loads(out.read_text())
    assert res["mode"] == "smoke"
    for sec in SECTIONS:
        assert sec in res, f"section {sec!r} missing"
        assert not (isinstance(res[sec], dict) and "error" in res[sec]), f"section {sec!r} failed:\n{res[sec]}"
    m = res["machine"]
    for k in ("cpu", "cores", "python", "numpy", "blas", "date"):
        assert m.get(k) is not None, k
    # the host's speed is probed before every section run and at the end
    h = m["host_speed"]
    assert set(h["probes_ms"]) == {s for s in res["section_s"]} | {"end"}
    assert 0 < h["fastest_ms"] <= h["slowest_ms"] and h["spread"] >= 1.0
    assert h["steady"] == (h["spread"] <= h["spread_limit"])
    assert "host speed" in p.stdout

    # agreement of the two solvers: compared somewhere in every solving section, all within tolerance
    ag = res["agreement"]
    assert ag["ok"], ag
    assert ag["compared"] >= 5
    assert ag["max_abs_dx"] < ag["tolerance"] <= 1e-6
    for case in res["paper_cases"]["models"].values():
        for row in case["cases"]:
            assert row["fast_converged"] and row["baseline_converged"] and row["agree"], row
    assert all(a["agree"] for m in res["sweep"]["models"].values() for a in m["agreement"])
    assert all(a["agree"] for a in res["sensitivity"]["agreement"])
    assert all(a["agree"] for a in res["batch"]["agreement"])
    assert res["scaling"]["bundled"] and res["scaling"]["synthetic"]
    # the FMU section built, stepped (C driver and fmpy) and checked an FMU of a corner and an axle
    fm = res["fmu"]
    if not fm.get("skipped"):
        for rows in fm["models"].values():
            assert rows and all(r["step_us"] > 0 and r["fmpy_step_us"] > 0 and r["errors"]["all@0"]["states"] > 0
                                for r in rows), rows

    # every target is reported with a verdict slot (met may be None when not measured), no timing asserted
    names = " | ".join(t["name"] for t in res["targets"])
    for needle in ("paper load case", "sweep step: median", "sweep step: p99", "variant solves", "rig run", "RSS",
                   "study: 100,000 variants", "study: 2 workers vs --serial"):
        assert needle in names, needle
    for t in res["targets"]:
        assert t["met"] in (True, False, None)
        if t["met"] is None:
            assert t["note"], t  # a reason when not measured
    # the whole-run section is for the full run; it checks its sources exist, and once looked for a
    # module that the issue-27 restructure had moved (kc/run.py): the full run then reported "not
    # available" and no figure. The only reason to skip it here is the smoke mode.
    for k in ("rig", "offline"):
        e = res["e2e"][k]
        assert e["available"] or e.get("reason", "").startswith("skipped in --smoke mode"), e.get("reason")
    from benchmarks import e2e
    for command in (e2e.rig_command, e2e.offline_command):  # what the full run would run
        argv, why = command(tmp_path / "e2e")
        assert argv and why is None, why
    # the first-run measurement (a fresh numba cache, ~30 s of compiling) is for the full run only
    assert res["first_run"]["skipped"] and res["first_run"]["reason"]
    # the discovery probe ran with the rig's Fast DDS profile and every join matched the subscriber
    d = res["discovery"]["with_profile"]
    assert d["profile_applied"] and d["joins"] == d["matched"] >= 1, d
    # the live rig answered every command of its smoke stream, once, in order (no timing asserted)
    r = res["live"]["rates"]["100"]
    assert r["sent"] == r["answered"] == 200 and r["lost"] == r["answered_twice"] == r["out_of_order"] == 0, r
    # and exited on SIGINT by itself (the bench kills a rig that does not, and says so)
    assert not r["phases_s"].get("rig_killed") and r["phases_s"]["rig_exit"] >= 0.0, r["phases_s"]
    # so did the reduced rig of benchmarks/live_floor.py (the full run measures it at 1 kHz)
    f = res["live"]["floor"]["pose"]
    assert f["sent"] == f["answered"] == 200 and f["lost"] == f["answered_twice"] == 0, f
    assert not f["phases_s"].get("rig_killed"), f["phases_s"]
    # the plant profile (benchmarks/plant.py) answered every command of its stream, once, in
    # order, with a full answer every 10th (the full run measures it at 1 kHz and its ladders)
    pl = res["plant"]["main"]
    assert pl["sent"] == pl["answered"] == 200 and pl["lost"] == pl["answered_twice"] == pl["out_of_order"] == 0, pl
    assert pl["full_answers"] == 20 and not pl["phases_s"].get("rig_killed"), pl
    assert "Targets" in p.stdout  # the table was printed


def test_only_run_whose_section_fails_keeps_that_sections_previous_figures(tmp_path):
    """``--only SECTION`` merges into the committed results file: a section that fails now must
    not replace the figures it had (they were measured, and the file is committed); the failure
    is kept beside them and printed."""
    import json

    from benchmarks.__main__ import _keep_other_sections
    from benchmarks.report import text

    path = tmp_path / "results.json"
    old = {"mode": "full", "study": {"speedup_2_workers": 1.9}, "other": {"x": 1},
           "section_s": {"study": 300.0, "other": 5.0}}
    path.write_text(json.dumps(old))
    now = {"mode": "full", "machine": {"date": "today"}, "solver": {"git_commit": "abc"},
           "study": {"error": "Traceback ...\nStudyOutputError: the study folder exists"},
           "section_s": {"study": 12.0}}
    _keep_other_sections(now, path, ["study"])
    assert now["study"] == {"speedup_2_workers": 1.9}
    assert now["other"] == {"x": 1}
    assert now["section_s"]["study"] == 300.0
    assert now["failed_attempts"]["study"]["git_commit"] == "abc"
    assert "study" not in now["merged"]
    assert ("section study FAILED in the run of today (commit abc): StudyOutputError: the study folder exists; "
            "its figures above are the previous run's") in text({"failed_attempts": now["failed_attempts"]})

    # a later run of the section that succeeds replaces the figures and clears the failure
    path.write_text(json.dumps(now))
    again = {"mode": "full", "machine": {"date": "tomorrow"}, "solver": {"git_commit": "def"},
             "study": {"speedup_2_workers": 1.95}, "section_s": {"study": 301.0}}
    _keep_other_sections(again, path, ["study"])
    assert again["study"] == {"speedup_2_workers": 1.95}
    assert "failed_attempts" not in again
    assert again["merged"]["study"]["git_commit"] == "def"


def test_long_run_reports_the_pair_whose_marginal_cost_is_the_median():
    """The full plan measures each long-run pair three times (one pair's marginal cost varies by
    about 0.1 ms a step with the host): every figure comes from the median pair, and every pair's
    marginal cost is kept beside it."""
    from benchmarks.long_run import _median_pair, text_lines

    def pair(marginal, growth):
        runs = [{"steps": 1000, "rc": 0, "wall_s": 3.0, "wall_ms_per_step": 3.0, "peak_rss_mb": 300.0},
                {"steps": 10000, "rc": 0, "wall_s": 3.0 + 9 * marginal, "wall_ms_per_step": 1.2,
                 "peak_rss_mb": 300.0 + growth}]
        return {"runs": runs, "marginal_ms_per_step": marginal, "rss_growth_mb": growth,
                "rss_growth_kb_per_step": growth * 1024 / 9000, "verdict": "flat"}

    got = _median_pair([pair(1.10, 1.0), pair(0.95, 2.0), pair(1.02, 3.0)])
    assert got["marginal_ms_per_step"] == 1.02 and got["rss_growth_mb"] == 3.0
    assert got["marginal_ms_per_step_repeats"] == [1.10, 0.95, 1.02]
    line = text_lines({"offline": got})[0]
    assert "one more step 1.02 ms (median of 3 pairs: 1.10, 0.95, 1.02)" in line, line
    one = _median_pair([pair(0.9, 1.0)])
    assert one["marginal_ms_per_step"] == 0.9 and "median of" not in text_lines({"offline": one})[0]
