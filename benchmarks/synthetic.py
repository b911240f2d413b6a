"""Synthetic larger models, to show how solve time grows with the number of unknowns.

``corners_model(k)`` is k copies of the paper's double wishbone corner (``double_wishbone.yaml`` or
the nonlinear one), side by side along X, 1 m apart, all on the same chassis and the same rack:
32 * k unknowns (3 rigid bodies + 2 spring rods per corner). The corners do not interact, so the
answer of every corner is the single-corner answer; the solver does not know that and solves the
whole 32k x 32k system (dense Jacobian, dense LU), which is what a large suspension costs it.

The model is built as YAML text and loaded with ``model_from_text``, through the same validation
as a user's file. Corner 0 keeps the original names (so it is the wheel declared to the model);
corner j > 0 has every hardpoint, body, spring rod and bushing suffixed ``_c<j>``.
"""
from __future__ import annotations

import copy
from pathlib import Path

import yaml

from virtual_kc.model.loading import model_from_text
from virtual_kc.resources import resolve_resource
from virtual_kc.solver.loads import LoadCase, PointLoad

SPACING_mm = 1000.0
RESERVED = ("chassis", "rack")


def corners_text(k: int, base: str = "double_wishbone.yaml") -> str:
    """YAML text of a model with ``k`` independent copies of the corner in ``base``."""
    if k < 1:
        raise ValueError("k must be at least 1")
    src = yaml.safe_load(Path(resolve_resource(base, "config")).read_text())
    out = {key: copy.deepcopy(src[key]) for key in ("units", "side")}
    out["name"] = f"synthetic_{k}_corners_{src['name']}"
    out["description"] = (f"{k} independent copies of {src['name']} side by side along X "
                          f"({SPACING_mm:.0f} mm apart): {32 * k} unknowns for the paper corner")
    if "bushing_types" in src:
        out["bushing_types"] = copy.deepcopy(src["bushing_types"])
    hp, bodies, rods, bushings = {}, {}, {}, {}
    for j in range(k):
        sfx = "" if j == 0 else f"_c{j}"
        ren = (lambda n, sfx=sfx: n if n in RESERVED else f"{n}{sfx}")
        for n, p in src["hardpoints"].items():
            hp[ren(n)] = [float(p[0]) - j * SPACING_mm, float(p[1]), float(p[2])]
        for n, b in src.get("bodies", {}).items():
            nb = copy.deepcopy(b)
            nb["points"] = [ren(p) for p in b.get("points", [])]
            if "reference" in b:
                nb["reference"] = ren(b["reference"])
            bodies[ren(n)] = nb
        for n, r in src.get("spring_rods", {}).items():
            nr = copy.deepcopy(r)
            nr["ends"] = [ren(e) for e in r["ends"]]
            rods[ren(n)] = nr
        for n, b in src["bushings"].items():
            nb = copy.deepcopy(b)
            nb["connects"] = [ren(c) for c in b["connects"]]
            nb["at"] = ren(b["at"])
            bushings[ren(n)] = nb
    out.update(hardpoints=hp, bodies=bodies, spring_rods=rods, bushings=bushings)
    if "rack" in src:
        out["rack"] = copy.deepcopy(src["rack"])
    out["wheel"] = copy.deepcopy(src["wheel"])
    return yaml.safe_dump(out, sort_keys=False)


def corners_model(k: int, base: str = "double_wishbone.yaml"):
    return model_from_text(corners_text(k, base), file=f"<synthetic {k} x {base}>")


def corners_load(model, k: int, force_N=(0.0, 0.0, 4709.0), base_wheel=None) -> LoadCase:
    """The same contact-patch force on every corner (corner 0 is the model's declared wheel)."""
    w = model.wheel
    loads = []
    for j in range(k):
        sfx = "" if j == 0 else f"_c{j}"
        loads.append(PointLoad(f"{w.carrier}{sfx}", f"{w.contact_patch}{sfx}", tuple(float(v) for v in force_N)))
    return LoadCase(loads=tuple(loads))
