"""The module import graph of cgfem and cgfem_cli has no cycle; `import cgfem` and the config stay light.

The graph is read from the source with `ast`: every ``import`` and ``from ... import`` at any level
(inside functions too: an import inside a function may save start-up time, never hide a circle),
relative imports resolved, blocks under ``if TYPE_CHECKING:`` skipped (their else branch counts).
``from pkg import name`` is an import of ``pkg.name`` when that is a module, else of ``pkg``.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cgfem", "cgfem_cli")


def modules(root: Path, packages=PACKAGES) -> dict[str, tuple[Path, bool]]:
    """{dotted module name: (file, is a package __init__)} of every .py file in `packages`."""
    found = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            found[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return found


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _nodes(node: ast.AST):
    yield node
    if isinstance(node, ast.If) and _is_type_checking(node.test):
        children = node.orelse
    else:
        children = ast.iter_child_nodes(node)
    for child in children:
        yield from _nodes(child)


def _known(name: str, mods) -> str | None:
    """`name` if it is one of our modules, else its longest prefix that is (None: not ours)."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in mods:
            return candidate
    return None


def imports_of(name: str, mods) -> set[str]:
    """The modules of `mods` that module `name` imports anywhere in its file."""
    path, is_pkg = mods[name]
    package = name if is_pkg else name.rpartition(".")[0]
    out = set()
    for node in _nodes(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.update(filter(None, (_known(a.name, mods) for a in node.names)))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - (node.level - 1)])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            for alias in node.names:
                target = f"{base}.{alias.name}"
                found = target if target in mods else _known(base, mods)
                if found:
                    out.add(found)
    return out


def import_graph(root: Path = ROOT, packages=PACKAGES) -> dict[str, set[str]]:
    mods = modules(root, packages)
    return {name: imports_of(name, mods) for name in mods}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (a -> ... -> a) per strongly connected component with a cycle (Tarjan)."""
    index, low, stack, on_stack, comps = {}, {}, [], set(), []

    def connect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                comps.append(set(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph) + 100))
    for v in sorted(graph):
        if v not in index:
            connect(v)
    out = []
    for comp in comps:
        start = min(comp)
        path, seen = [start], {start}
        while True:        # walk inside the component until a module repeats
            nxt = sorted(w for w in graph[path[-1]] if w in comp)
            nxt = [w for w in nxt if w == start] or [w for w in nxt if w not in seen] or nxt
            path.append(nxt[0])
            if nxt[0] in seen:
                out.append(path[path.index(nxt[0]):])
                break
            seen.add(nxt[0])
    return out


def test_no_import_cycles():
    graph = import_graph()
    assert len(graph) > 50 and "cgfem.config.keys" in graph["cgfem.config.load"]
    found = cycles(graph)
    assert not found, "import cycles:\n" + "\n".join(" -> ".join(c) for c in found)


def test_the_graph_sees_function_level_imports_and_skips_type_checking(tmp_path):
    """A circle through an import inside a function is found (relative and `from pkg import module`
    forms); the same imports under `if TYPE_CHECKING:` are no circle."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from .sub import b\n    return b\n")
    (pkg / "sub" / "b.py").write_text("import os\n\n\nclass C:\n    def g(self):\n        from pkg import a\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.a import f\n"
                              "else:\n    import pkg.sub\n")
    graph = import_graph(tmp_path, ("pkg",))
    assert graph["pkg.a"] == {"pkg.sub.b"} and graph["pkg.sub.b"] == {"pkg.a"}
    assert graph["pkg.c"] == {"pkg.sub"}
    assert cycles(graph) == [["pkg.a", "pkg.sub.b", "pkg.a"]]
    (pkg / "a.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .sub import b\n")
    assert cycles(import_graph(tmp_path, ("pkg",))) == []


def test_import_cgfem_and_its_config_load_no_numerics():
    code = ("import sys, cgfem, cgfem.config, cgfem.config.keys, cgfem.config.schedule\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'numba', 'pandas', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
