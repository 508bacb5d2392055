"""The package's import graph has no cycles (issue 28, item 3).

Walked statically (``ast``) over every module of ``lqverify/``: an edge for
each import executed when the module is imported -- the module-level
``import`` and ``from ... import`` statements (also inside a module-level
``try``), resolved to modules, together with the parent packages whose
``__init__`` such an import runs.  Imports inside functions (deferred on
purpose: scipy, cvxpy, the optional extras) and those under ``if
TYPE_CHECKING:`` do not run at import time and are not edges."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "lqverify"


def _modules() -> dict[str, Path]:
    out = {}
    for p in ROOT.rglob("*.py"):
        parts = list(p.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _edges(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    targets: set[str] = set()
    for node in ast.parse(path.read_text()).body:
        stmts = node.body if isinstance(node, ast.Try) else [node]
        for n in stmts:
            if isinstance(n, ast.ImportFrom):
                if n.level:
                    base = ".".join(here[:len(here) - (n.level - 1)] + ([n.module] if n.module else []))
                else:
                    base = n.module or ""
                for alias in n.names:
                    sub = f"{base}.{alias.name}"
                    targets.add(sub if sub in modules else base)
            elif isinstance(n, ast.Import):
                targets.update(alias.name for alias in n.names)
    edges = set()
    for t in targets:
        parts = t.split(".")
        for k in range(1, len(parts) + 1):   # importing a.b.c runs a/__init__ and a/b/__init__
            edges.add(".".join(parts[:k]))
    return {e for e in edges if e in modules and e != name and not name.startswith(e + ".")}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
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
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    modules = _modules()
    graph = {name: _edges(name, path, modules) for name, path in modules.items()}
    assert len(graph) > 40 and graph["lqverify.cli"]     # the walk sees the package
    cycles = _cycles(graph)
    assert not cycles, "\n".join(
        " -> ".join(c) + "  (" + "; ".join(f"{a} imports {sorted(graph[a] & set(c))}" for a in c) + ")"
        for c in cycles)


def test_the_walk_finds_a_cycle_through_a_package_init():
    """The broken twin: policy -> riccati.stein runs riccati/__init__, which
    imports best_response, which imports policy (the cycle of issue 28)."""
    graph = {"lqverify.policy": {"lqverify.riccati", "lqverify.riccati.stein"},
             "lqverify.riccati": {"lqverify.riccati.best_response"},
             "lqverify.riccati.best_response": {"lqverify.policy"},
             "lqverify.riccati.stein": set()}
    assert _cycles(graph) == [["lqverify.policy", "lqverify.riccati",
                               "lqverify.riccati.best_response"]]
