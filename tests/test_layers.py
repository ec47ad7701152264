"""The package's layers run one way: every import goes from a higher layer to a lower one.

The imports are read from the source with ``ast`` (module level and inside
functions alike: a lazy import is still a dependency), including
``from msslam_teach import x`` and relative imports. ``LAYERS`` is the order
CONTRIBUTING.md documents; a new subpackage or top-level module must be
given its place there.

Run as a script to print the graph: ``python tests/test_layers.py``.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "msslam_teach"

LAYERS = (
    ("errors",),
    ("checks", "seeds", "stats"),
    ("world",),
    ("metrics",),
    ("io",),
    ("sensing",),
    ("simconfig",),
    ("localization",),
    ("learning",),
    ("slam",),
    ("sim",),
    ("experiments",),
    ("lab",),
    ("viz",),
    ("grading",),
    ("classroom",),
    ("bench",),
    ("commands",),
    ("cli",),
    ("__main__",),
)
"""Lowest first. A unit (subpackage or top-level module) may import only
units of strictly lower layers (and itself); units that share a layer may
not import each other."""

RANK = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}


def _unit(module: str, package: str) -> str | None:
    parts = module.split(".")
    if parts[0] != package or len(parts) < 2:
        return None
    return parts[1]


def import_graph(root: Path = PACKAGE) -> dict:
    """``{(src_unit, dst_unit): ["file.py:line", ...]}`` for every import between two units of the package at ``root``."""
    package = root.name
    edges = defaultdict(list)
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        src = rel.parts[0].removesuffix(".py")
        if src == "__init__":
            continue  # the package's own __init__ imports nothing of the package
        here = [package, *rel.parts[:-1]]  # the module's package, for relative imports
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = here[: len(here) - node.level + 1] if node.level else []
                module = ".".join(base + ([node.module] if node.module else [])) if node.level else (node.module or "")
                # "from pkg import sub": each name may be a submodule
                targets = [module] + [f"{module}.{a.name}" for a in node.names] if module == package else [module]
            for target in targets:
                dst = _unit(target, package)
                if dst is not None and dst != src:
                    edges[(src, dst)].append(f"{rel}:{node.lineno}")
    return dict(edges)


def upward_edges(edges: dict) -> list:
    """The edges that do not go to a strictly lower layer, with where they are."""
    bad = []
    for (src, dst), where in sorted(edges.items()):
        if src not in RANK or dst not in RANK:
            continue  # reported by test_every_unit_has_a_layer
        if RANK[dst] >= RANK[src]:
            bad.append(f"{src} -> {dst} ({', '.join(where[:4])})")
    return bad


def units(root: Path = PACKAGE) -> set:
    out = {p.name for p in root.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    out |= {p.stem for p in root.glob("*.py") if p.stem != "__init__"}
    return out


def test_no_upward_edge():
    bad = upward_edges(import_graph())
    assert not bad, "imports against the layer order (CONTRIBUTING.md, tests/test_layers.py LAYERS):\n" + "\n".join(bad)


FILTERS = ("localization", "learning", "slam")
"""The filters: they read readings from any source (the simulator, the robot, a log) and import none of them."""


def test_the_filters_do_not_import_the_simulator():
    """The simulator is one source of readings among others: it sits above every filter, and no filter imports it.

    Its settings (``simconfig``) and the route geometry (``world.route``) are below the filters.
    """
    assert all(RANK["simconfig"] < RANK[f] < RANK["sim"] < RANK["experiments"] for f in FILTERS)
    edges = import_graph()
    found = {f: edges[(f, "sim")] for f in FILTERS if (f, "sim") in edges}
    assert not found, f"a filter imports the simulator: {found}"


def test_every_unit_has_a_layer():
    missing = sorted(units() - set(RANK))
    assert not missing, f"give {', '.join(missing)} a place in LAYERS (tests/test_layers.py) and in CONTRIBUTING.md"


def test_the_reader_sees_every_kind_of_import(tmp_path):
    """An upward edge of each form is found: plain, from-import, lazy, relative, ``from pkg import sub``."""
    pkg = tmp_path / "msslam_teach"
    for d in ("world", "slam", "viz"):
        (pkg / d).mkdir(parents=True)
        (pkg / d / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "checks.py").write_text("")
    (pkg / "world" / "a.py").write_text("import msslam_teach.slam.x\n")
    (pkg / "world" / "b.py").write_text("def f():\n    from msslam_teach.viz import y\n")
    (pkg / "world" / "c.py").write_text("from ..slam import z\n")
    (pkg / "world" / "d.py").write_text("from msslam_teach import viz, checks\n")
    (pkg / "slam" / "e.py").write_text("from msslam_teach.world.a import q\nfrom . import e2\n")
    edges = import_graph(pkg)
    assert edges[("world", "slam")] == ["world/a.py:1", "world/c.py:1"]
    assert edges[("world", "viz")] == ["world/b.py:2", "world/d.py:1"]
    assert edges[("world", "checks")] == ["world/d.py:1"]
    assert ("slam", "world") in edges and ("slam", "slam") not in edges
    # world -> checks goes down (checks is below world), slam -> world too; the other two go up
    assert [b.split(" (")[0] for b in upward_edges(edges)] == ["world -> slam", "world -> viz"]


def main() -> int:
    edges = import_graph()
    for (src, dst), where in sorted(edges.items(), key=lambda e: (RANK.get(e[0][0], 99), e[0][0], RANK.get(e[0][1], 99))):
        print(f"{src} -> {dst}  ({len(where)} imports, e.g. {where[0]})")
    bad = upward_edges(edges)
    print("upward edges:", bad or "none")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
