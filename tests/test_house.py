"""The house: the package layout shows the architecture. No import cycles among the project's
modules (module- and function-level imports alike, read with ast), no crowded package top,
every subpackage says what it holds, the core never imports the viewer stack (not even inside
a function), and ``import ckanio`` stays light."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ckanio", "workbench")


def modules(root: Path = ROOT) -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in (root / pkg).rglob("*.py"):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the project modules it imports (an import of a package's own parent is not an edge:
    importing ``a.b.c`` runs ``a.b`` first by Python's rules, whatever ``a.b.c`` does)."""
    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    pkg = m.split(".") if f.name == "__init__.py" else m.split(".")[:-1]
                    base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
                targets = [f"{base}.{a.name}" for a in node.names] + [base]
            else:
                continue
            for t in targets:
                r = resolve(t)
                if r and r != m and not m.startswith(r + "."):
                    graph[m].add(r)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_cycle_finder_finds_planted_cycles():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e2"}, "e2": {"e"}, "f": set()}
    assert sorted(cycles(g)) == [["a", "b", "c"], ["e", "e2"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_cycle_finder_reads_function_level_imports(tmp_path):
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "ckanio" / "a.py").write_text("def f():\n    from ckanio.b import g\n")
    (tmp_path / "ckanio" / "b.py").write_text("from ckanio import a\n")
    assert cycles(import_graph(modules(tmp_path))) == [["ckanio.a", "ckanio.b"]]


def test_no_import_cycles():
    found = cycles(import_graph(modules()))
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_the_core_never_imports_the_viewer_stack():
    graph_mods = modules()
    bad = []
    for m, f in graph_mods.items():
        if not m.startswith("ckanio"):
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            bad += [f"{m}: {n}" for n in names if n.split(".")[0] in ("workbench", "rerun", "viser", "plotly")]
    assert not bad, bad


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_tops_are_not_crowded_and_every_room_says_what_it_holds(pkg):
    top = [p for p in (ROOT / pkg).iterdir() if p.name not in ("__init__.py", "__main__.py", "__pycache__", "py.typed")]
    assert len(top) <= 10, sorted(p.name for p in top)
    for init in (ROOT / pkg).rglob("__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and len(doc) > 40, f"{init.relative_to(ROOT)} has no paragraph saying what the package holds"


def test_no_module_shadows_the_standard_library():
    names = set(sys.stdlib_module_names)
    shadows = [m for m in modules() if m.rpartition(".")[2] in names]
    assert not shadows, shadows


def test_import_ckanio_is_light():
    code = ("import sys, ckanio; heavy = [m for m in ('torch', 'h5py', 'pandas', 'ckanio.models', 'ckanio.engine') "
            "if m in sys.modules]; print(heavy); sys.exit(1 if heavy else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-c", "import ckanio; print(ckanio.TrainConfig().lr, ckanio.list_models()[0])"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.split()[0] == "0.0001", r.stdout + r.stderr
