"""heightnav's internal import graph: cycles and imports that run up the layers.

    python dev/import_graph.py            # module-level imports (what loading a module runs)
    python dev/import_graph.py --all      # also imports inside functions

Folders are layers, bottom up: maps (file IO beside the data), crowds, extras (what is
installed), modelfile (the shipped weights' format); config, seeds, _numba_cache,
_version; core (protocols, runner, metrics, checkpoint format); sim; policies; rl;
eval; viz, deploy; then the entry points (cli, app, api, gym, sweep, ship, bench). A
module's layer is its folder's, with no per-module exceptions. An import from a lower
layer into a higher one is "upward"; CI runs ``--all`` and fails on any upward import or
cycle.
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "heightnav"
LAYERS = {"maps": -1, "crowds": -1, "extras": -1, "modelfile": -1,
          "config": 0, "seeds": 0, "_numba_cache": 0, "_version": 0, "models": 0,
          "scenarios": 0, "configs": 0,
          "core": 1, "sim": 2, "policies": 3, "rl": 4, "eval": 5, "viz": 6, "deploy": 6}
"""Each package's (or top-level module's) layer; every other top-level module (cli, app,
api, gym, sweep, ship, bench, argtypes, ...) is an entry point: the top layer."""
TOP = 7


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path, top_only: bool) -> set[str]:
    tree = ast.parse(path.read_text())
    mod = module_name(path)
    pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    nodes = tree.body if top_only else list(ast.walk(tree))
    out = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [target] + [f"{target}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for n in names:
            if n.startswith("heightnav"):
                out.add(n)
    return out


def layer(mod: str) -> int:
    """A module's layer: its top-level package's (folders are layers; no exceptions)."""
    parts = mod.split(".")
    return LAYERS.get(parts[1], TOP) if len(parts) > 1 else TOP


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--all", action="store_true")
    args = ap.parse_args()
    files = {module_name(p): p for p in SRC.rglob("*.py")}
    graph = {}
    for mod, path in files.items():
        targets = set()
        for name in imports(path, top_only=not args.all):
            while name and name not in files:
                name = name.rsplit(".", 1)[0] if "." in name else ""
            if name and name != mod:
                targets.add(name)
        graph[mod] = targets
    upward = sorted((a, b) for a, deps in graph.items() for b in deps
                    if layer(b) > layer(a) and b != "heightnav")
    # cycles: strongly connected components with more than one module
    index, low, stack, on, sccs = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                sccs.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            visit(v)
    kind = "all imports" if args.all else "module-level imports"
    print(f"{kind}: {len(graph)} modules, {len(sccs)} cycles, {len(upward)} upward imports")
    for comp in sccs:
        print("  cycle:", " <-> ".join(comp))
    for a, b in upward:
        print(f"  upward: {a} -> {b}")
    return 1 if (sccs or upward) else 0


if __name__ == "__main__":
    sys.exit(main())
