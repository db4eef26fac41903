"""The modules of where_pkg import each other without cycles, but for two that issue 15
names (item 2): layout.py parses the fusion block through the rule registry, whose rules
take layouts; and the registry imports the rules, which register themselves with it.
Every import counts, at module level or in a function, and importing a submodule from
outside its packages imports them too. Pure core: read with ast, nothing imported."""
from __future__ import annotations

import ast
import os

from conftest import ROOT

PACKAGE = "where_pkg"
#: The two cycles left: removing these edges (layout's import of the registry and of the
#: fusion package that import runs; the registry's of the rules) must leave none.
KNOWN = {("where_pkg.layout", "where_pkg.fusion.registry"),
         ("where_pkg.layout", "where_pkg.fusion"),
         *(("where_pkg.fusion.registry", f"where_pkg.fusion.{rule}")
           for rule in ("distance", "paper", "where"))}


def modules() -> dict[str, str]:
    """Module name -> file, for every module of the package."""
    out = {}
    for folder, _, files in os.walk(os.path.join(ROOT, PACKAGE)):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                dotted = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
                out[dotted.removesuffix(".__init__")] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports (and their packages)."""
    found = modules()
    graph = {name: set() for name in found}
    for name, path in found.items():
        package = name if path.endswith("__init__.py") else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(open(path, encoding="utf-8").read())):
            if isinstance(node, ast.ImportFrom):
                base = package.split(".")[:len(package.split(".")) - node.level + 1] \
                    if node.level else []
                target = ".".join(base + ([node.module] if node.module else []))
                targets = [target] + [f"{target}.{alias.name}" for alias in node.names]
            elif isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                continue
            for target in targets:
                parts = target.split(".")
                # The module and every package above it but the root, all imported first
                # (but a package this module is in: it is being imported already).
                for k in range(2, len(parts) + 1):
                    dotted = ".".join(parts[:k])
                    if (dotted in graph and dotted != name
                            and not name.startswith(dotted + ".")):
                        graph[name].add(dotted)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, edges = work[-1]
            nxt = next(edges, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    out.append(sorted(component))
    return out


def test_the_graph_is_read():
    graph = import_graph()
    assert len(graph) > 50
    assert "where_pkg.geometry" in graph["where_pkg.layout"]
    assert "where_pkg.fusion.registry" in graph["where_pkg.layout"]   # in a function
    assert "where_pkg.sim" in graph["where_pkg.evaluation.oracle"]     # a package above
    assert "where_pkg.fusion" not in graph["where_pkg.fusion.where.rule"]  # its own


def test_a_cycle_is_found():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle_but_the_known_one():
    graph = import_graph()
    for source, target in KNOWN:
        graph[source].discard(target)
    assert cycles(graph) == []
