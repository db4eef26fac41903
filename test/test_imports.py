"""The modules of where_pkg import each other without cycles. Every import counts, at
module level or in a function, and importing a submodule from outside its packages imports
them too; only the imports under ``if TYPE_CHECKING:`` do not, since they never run (the
fusion rules name the Layout type that way, and the layout parses its fusion block through
the rule registry). Pure core: read with ast, nothing imported."""
from __future__ import annotations

import ast
import os

from conftest import ROOT

PACKAGE = "where_pkg"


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
        for node in run_time_nodes(ast.parse(open(path, encoding="utf-8").read())):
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


def run_time_nodes(tree: ast.AST):
    """Every node of ``tree`` but those under ``if TYPE_CHECKING:`` (its else branch runs)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))


def _is_type_checking(test: ast.expr) -> bool:
    return ((isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
            or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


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
    assert "where_pkg.fusion.registry" in graph["where_pkg.fusion.settings"]
    assert "where_pkg.layout" in graph["where_pkg.ros.demo_node"]        # in a function
    assert "where_pkg.sim" in graph["where_pkg.evaluation.oracle"]     # a package above
    assert "where_pkg.fusion" not in graph["where_pkg.fusion.where.rule"]  # its own
    assert "where_pkg.layout" not in graph["where_pkg.detections"]     # for types only


def test_type_checking_imports_are_left_out_but_their_else_is_not():
    tree = ast.parse("if TYPE_CHECKING:\n    import a\nelse:\n    import b\n"
                     "if typing.TYPE_CHECKING:\n    import c\n")
    names = {alias.name for node in run_time_nodes(tree) if isinstance(node, ast.Import)
             for alias in node.names}
    assert names == {"b"}


def test_a_cycle_is_found():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_the_layers_stay_apart():
    """The dataset importers read files without the simulator (the simulator writes its runs
    in their format); the depth pipeline and the trackers read their settings without the
    fusion rules; config.py is the bottom layer."""
    graph = import_graph()

    def reaches(source: str, prefix: str) -> list[str]:
        return sorted(t for m in graph if m == source or m.startswith(source + ".")
                      for t in graph[m] if t == prefix or t.startswith(prefix + "."))

    assert reaches("where_pkg.datasets", "where_pkg.sim") == []
    assert reaches("where_pkg.depth", "where_pkg.fusion") == []
    assert reaches("where_pkg.tracking", "where_pkg.fusion") == []
    assert graph["where_pkg.config"] == set()
