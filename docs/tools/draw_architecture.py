"""Draws docs/images/architecture.png: the layers of .importlinter, top to bottom, each layer's
packages as boxes with their module count and lines, and an arrow for every package that imports
another, labelled with the number of import statements (read by grimp, import-linter's own graph,
so function-level imports count). Run from the repo root:

    python docs/tools/draw_architecture.py [OUT.png]

The picture is drawn from the code, not by hand; tests/test_architecture.py draws it into a temporary
folder and checks that every arrow points down the layers."""
from __future__ import annotations

import configparser
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

ROLE = {  # one line per package: what it holds (docs/architecture.md says more)
    "cli": "the virtual-kc command", "ros": "the ROS 2 rig node", "study": "studies and the fit (Dask)",
    "apps": "run and modes commands", "report": "report.html and plots", "recording": "export of a run",
    "sinks": "CSV, ROS, MCAP, Rerun", "measurement": "a K&C rig's measured tests",
    "kc": "sequences, runner, step stream", "analysis": "metrics of a solved state",
    "solver": "Newton, kernel, equilibrium", "model": "config -> frozen model", "errors": "error types",
    "signals": "SIGINT/SIGTERM", "resources": "bundled files",
}


def layers(root: Path = ROOT) -> list:
    """The layers of the layers contract, top first: a list of lists of package names."""
    cfg = configparser.ConfigParser()
    cfg.read(root / ".importlinter")
    text = cfg["importlinter:contract:layers"]["layers"]
    return [[p.strip() for p in line.split("|")] for line in text.strip().splitlines() if line.strip()]


def package_edges(package: str = "virtual_kc") -> dict:
    """{(importer, imported): count} between the top-level names of the package (subpackages and
    top-level modules), from every import statement."""
    import grimp

    graph = grimp.build_graph(package, cache_dir=None)
    edges = {}
    for importer in graph.modules:
        a = importer.split(".")
        if len(a) < 2:
            continue
        for imported in graph.find_modules_directly_imported_by(importer):
            b = imported.split(".")
            if len(b) < 2 or a[1] == b[1]:
                continue
            n = len(graph.get_import_details(importer=importer, imported=imported)) or 1
            edges[(a[1], b[1])] = edges.get((a[1], b[1]), 0) + n
    return edges


def package_sizes(root: Path = ROOT, package: str = "virtual_kc") -> dict:
    """{name: (modules, lines)} per top-level name."""
    out = {}
    for p in (root / package).rglob("*.py"):
        rel = p.relative_to(root / package).parts
        name = rel[0][:-3] if len(rel) == 1 else rel[0]
        m, n = out.get(name, (0, 0))
        out[name] = (m + 1, n + len(p.read_text(encoding="utf-8").splitlines()))
    return out


def draw(out: Path, root: Path = ROOT) -> dict:
    """Draws the picture into ``out``; returns {"layers", "edges", "upward"} (upward: edges that
    point up or sideways, which the contract forbids)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    lay = layers(root)
    edges = package_edges()
    sizes = package_sizes(root)
    level = {p: i for i, row in enumerate(lay) for p in row}
    width, row_h, box_w, box_h = 16.0, 1.25, 2.5, 0.74
    pos = {}
    for i, row in enumerate(lay):
        y = -i * row_h
        for j, p in enumerate(row):
            x = (j + 1) * width / (len(row) + 1)
            pos[p] = (x, y)
    fig, ax = plt.subplots(figsize=(16.5, 1.1 + row_h * len(lay)), dpi=110)
    for i, row in enumerate(lay):
        ax.text(0.1, -i * row_h, f"layer {i + 1}", va="center", ha="left", fontsize=9, color="0.45")
    for p, (x, y) in pos.items():
        m, n = sizes.get(p, (0, 0))
        ax.add_patch(FancyBboxPatch((x - box_w / 2, y - box_h / 2), box_w, box_h, boxstyle="round,pad=0.04",
                                    fc="#e8f0fb", ec="#2b5d9b", lw=1.2, zorder=3))
        label = p + ("/" if (root / "virtual_kc" / p).is_dir() else ".py")
        ax.text(x, y + 0.19, label, ha="center", va="center", fontsize=11, weight="bold", zorder=4)
        ax.text(x, y - 0.04, ROLE.get(p, ""), ha="center", va="center", fontsize=8.5, zorder=4)
        ax.text(x, y - 0.24, f"{m} modules, {n:,} lines", ha="center", va="center", fontsize=7.5, color="0.35",
                zorder=4)
    upward = []
    for (a, b), n in sorted(edges.items()):
        if a not in pos or b not in pos:
            continue
        if level[b] <= level[a]:
            upward.append((a, b))
        (x0, y0), (x1, y1) = pos[a], pos[b]
        skip = level[b] - level[a]
        ax.add_patch(FancyArrowPatch((x0, y0 - box_h / 2), (x1, y1 + box_h / 2), arrowstyle="-|>", mutation_scale=10,
                                     connectionstyle=f"arc3,rad={0.12 if skip > 1 else 0.0}",
                                     color="crimson" if (a, b) in upward else ("0.25" if skip == 1 else "0.6"),
                                     lw=0.5 + min(n, 40) / 20, zorder=2, alpha=0.8))
    ax.set_xlim(0, width)
    ax.set_ylim(-(len(lay) - 1) * row_h - 0.7, 0.7)
    ax.axis("off")
    ax.set_title("virtual_kc: layers (.importlinter), each imports only those below it; arrow width ~ import statements",
                 fontsize=12)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return {"layers": lay, "edges": edges, "upward": upward}


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "images" / "architecture.png"
    res = draw(target)
    print(f"{target}: {sum(len(r) for r in res['layers'])} packages in {len(res['layers'])} layers, "
          f"{len(res['edges'])} package imports, {len(res['upward'])} upward")
