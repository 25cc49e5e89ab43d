"""Imports inside ``src/mrta`` run one way: no circles, no detour through the facade.

Every ``import`` statement counts: at the top of a module, inside a function
(the lazy imports that keep ``mrta --help`` fast) and under
``TYPE_CHECKING``. A package ``__init__`` that re-exports names of its own
modules adds no edge; a module importing such a name depends on the module
that defines it.
"""

from __future__ import annotations

import ast
from collections import deque
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: The command-line layer: parsers, entry points and their shared options.
INTERFACE_MODULES = {
    "mrta.argtypes",
    "mrta.cli",
    "mrta.cli_options",
    "mrta.console",
    "mrta.lilim_cli",
}

Edge = tuple[str, int]  # imported module, line of the import


def module_files(src: Path, package: str) -> dict[str, Path]:
    """Dotted module name -> file, for every module of ``package`` under ``src``."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(tree: ast.Module, module: str, is_package: bool) -> list[tuple[str, str | None, int]]:
    """``(imported module, imported name or None, line)`` for every import in ``tree``."""
    here = module if is_package else module.rpartition(".")[0]
    found: list[tuple[str, str | None, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, None, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = here.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, base] if base else parts)
            found += [(base, alias.name, node.lineno) for alias in node.names]
    return found


def import_graph(src: Path, package: str) -> dict[str, dict[str, int]]:
    """Module -> {module it imports: first line}, within ``package``, re-exports resolved."""
    files = module_files(src, package)
    packages = {m for m, p in files.items() if p.name == "__init__.py"}
    raw = {m: _imports(ast.parse(p.read_text("utf-8")), m, m in packages) for m, p in files.items()}

    def owner(name: str) -> str | None:
        """The module of ``package`` that ``name`` (dotted, maybe a submodule) lies in."""
        while name and name not in files:
            name = name.rpartition(".")[0]
        return name or None

    # What each package __init__ re-exports from its own modules: name -> module.
    reexports: dict[str, dict[str, str]] = {m: {} for m in packages}
    for pkg in packages:
        for target, name, _ in raw[pkg]:
            if name is not None and target.startswith(pkg + ".") and target in files:
                reexports[pkg][name] = target

    def resolve(target: str, name: str | None) -> str | None:
        if name is not None and f"{target}.{name}" in files:
            return f"{target}.{name}"  # ``from pkg import submodule``
        seen = set()
        while name is not None and target in reexports and name in reexports[target]:
            if target in seen:
                break
            seen.add(target)
            target = reexports[target][name]
        return owner(target)

    graph: dict[str, dict[str, int]] = {m: {} for m in files}
    for module, imports in raw.items():
        for target, name, line in imports:
            if not (target == package or target.startswith(package + ".")):
                continue
            if module in packages and target.startswith(module + "."):
                continue  # a package re-exporting its own modules
            dep = resolve(target, name)
            if dep is not None and dep != module:
                graph[module].setdefault(dep, line)
    return graph


def circles(graph: dict[str, dict[str, int]]) -> list[list[Edge]]:
    """One circle per strongly connected group of modules, as ``(module, line)`` steps.

    Step ``k`` is a module and the line at which the module before it imports
    it; the last step is the first module again.
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                group = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    group.append(top)
                    if top == node:
                        break
                if len(group) > 1:
                    groups.append(sorted(group))
    found = []
    for group in groups:
        start, members = group[0], set(group)
        # Shortest way from start back to start inside the group.
        back: dict[str, str] = {}
        queue = deque([start])
        while queue:
            node = queue.popleft()
            if start in graph[node]:
                path = [node]
                while path[-1] != start:
                    path.append(back[path[-1]])
                path.reverse()  # start ... node
                steps = [(start, 0)]
                for a, b in zip(path, [*path[1:], start], strict=True):
                    steps.append((b, graph[a][b]))
                found.append(steps)
                break
            for nxt in sorted(graph[node]):
                if nxt in members and nxt not in back and nxt != start:
                    back[nxt] = node
                    queue.append(nxt)
    return found


def describe(circle: list[Edge]) -> str:
    """``a -> b (line 12) -> a (line 40)``."""
    head = circle[0][0]
    return " -> ".join([head, *(f"{m} (line {line})" for m, line in circle[1:])])


def _write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_finder_sees_top_level_lazy_typing_and_relative_circles(tmp_path: Path) -> None:
    """A circle through a function-level import, a TYPE_CHECKING one or a relative one is found."""
    src = _write(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/a.py": "import pkg.b\n",
            "pkg/b.py": "def f():\n    from pkg.a import x\n",
            "pkg/sub/__init__.py": "",
            "pkg/sub/c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from .d import y\n",
            "pkg/sub/d.py": "from pkg.sub import c\n",
            "pkg/e.py": "import pkg.a\n",
        },
    )
    found = sorted(describe(c) for c in circles(import_graph(src, "pkg")))
    assert found == [
        "pkg.a -> pkg.b (line 1) -> pkg.a (line 2)",
        "pkg.sub.c -> pkg.sub.d (line 3) -> pkg.sub.c (line 1)",
    ]


def test_finder_sees_through_reexports_and_ignores_the_packages_own(tmp_path: Path) -> None:
    """``from pkg import name`` depends on the module defining ``name``; re-exports add no edge."""
    src = _write(
        tmp_path,
        {
            "pkg/__init__.py": "from pkg.a import A\nfrom pkg.b import B\n",
            "pkg/a.py": "A = 1\n",
            "pkg/b.py": "from pkg import A\nB = 2\n",
            "pkg/c.py": "def f():\n    from pkg import B\n",
            "pkg/d.py": "from pkg.c import f\n",
        },
    )
    graph = import_graph(src, "pkg")
    assert graph["pkg"] == {}
    assert graph["pkg.b"] == {"pkg.a": 1}
    assert graph["pkg.c"] == {"pkg.b": 2}
    assert circles(graph) == []
    _write(tmp_path, {"pkg/a.py": "def g():\n    from pkg import B\n"})
    assert [describe(c) for c in circles(import_graph(src, "pkg"))] == [
        "pkg.a -> pkg.b (line 2) -> pkg.a (line 1)"
    ]


def test_no_import_circles_among_the_modules_of_mrta() -> None:
    """No module of ``mrta`` imports, directly or through others, one that imports it."""
    graph = import_graph(SRC, "mrta")
    assert len(graph) > 50
    found = [describe(c) for c in circles(graph)]
    if found:
        pytest.fail("import circles:\n" + "\n".join(found))


def _facade_names() -> set[str]:
    """Names that ``mrta/__init__.py`` binds itself (not its lazy re-exports)."""
    tree = ast.parse((SRC / "mrta" / "__init__.py").read_text("utf-8"))
    names = set()
    for node in tree.body:
        if isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    return names


def test_no_module_reaches_the_library_through_the_facade() -> None:
    """Inside ``mrta`` names come from the module defining them, not the top-level ``mrta``."""
    own = _facade_names()
    assert "__version__" in own
    files = module_files(SRC, "mrta")
    own |= {m.rpartition(".")[2] for m in files if m.count(".") == 1}  # ``from mrta import io``
    bad = []
    for module, path in files.items():
        if module == "mrta":
            continue
        tree = ast.parse(path.read_text("utf-8"))
        for target, name, line in _imports(tree, module, path.name == "__init__.py"):
            if target == "mrta" and (name is None or name not in own):
                bad.append(f"{module} line {line}: {'import mrta' if name is None else name}")
    assert bad == []


def is_interface(module: str) -> bool:
    """The command-line layer: ``mrta.cli`` and its helpers, every ``*.cli`` and ``__main__``."""
    last = module.rpartition(".")[2]
    return module in INTERFACE_MODULES or last in {"cli", "__main__"}


def test_the_library_does_not_import_the_command_line() -> None:
    """Only the command-line layer imports the command-line layer."""
    graph = import_graph(SRC, "mrta")
    bad = [
        f"{module} -> {dep}"
        for module, deps in sorted(graph.items())
        if not is_interface(module)
        for dep in sorted(deps)
        if is_interface(dep)
    ]
    assert bad == []
