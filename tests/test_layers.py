"""Layers that hold: model < assemble < core < io < apps < cli. A module imports only its own
layer and those below it, and no modules import each other round a cycle. Every import is
read from the source (AST): module-level, inside functions and under ``TYPE_CHECKING``."""

import ast
import re
from pathlib import Path

import socp

LAYERS = ("model", "assemble", "core", "io", "apps", "cli")
# The package's top-level modules: errors, defaults and the version belong with the model
# (every layer may use them); ``python -m socp`` is the command line.
TOP_LEVEL = {"socp.errors": "model", "socp.defaults": "model", "socp._version": "model", "socp.__main__": "cli"}

# Edges allowed against the order (none: the window search lives in apps since issue 26).
KNOWN_EDGES: set[tuple[str, str]] = set()


def _sources() -> dict[str, Path]:
    """Module name -> file, for the installed package (model/ and assemble/ install as
    socp.model and socp.assemble, so their files are found through the installed modules)."""
    roots = {"socp": Path(socp.__file__).parent, "socp.model": Path(socp.model.__file__).parent,
             "socp.assemble": Path(socp.assemble.__file__).parent}
    out = {}
    for prefix, root in roots.items():
        for path in root.rglob("*.py"):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            name = ".".join([prefix, *parts])
            if name.startswith(("socp.model", "socp.assemble")) and prefix == "socp":
                continue  # not there in an installed tree; a stray copy would not be imported
            out[name] = path
    return out


SOURCES = _sources()


def _is_package(name: str) -> bool:
    return SOURCES[name].name == "__init__.py"


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if _is_package(module) else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _root_export(name: str) -> str | None:
    """The module that defines a name of ``socp``'s lazy API (``from socp import solve``)."""
    target = socp._EXPORTS.get(name)
    return None if target is None else "socp" + target


def imports_of(module: str, source: str | None = None) -> set[str]:
    """The package's modules that ``module`` imports anywhere in its source."""
    tree = ast.parse(SOURCES[module].read_text(encoding="utf-8") if source is None else source)
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in SOURCES:
                    found.add(sub)  # a sub-module: the edge is to it
                elif target == "socp" and _root_export(alias.name):
                    found.add(_root_export(alias.name))  # the facade: the module behind the name
                else:
                    found.add(target)
    return {name for name in found if name in SOURCES and name != module}


def layer_of(module: str) -> int | None:
    """The layer's index, None for the package's facade (``socp/__init__.py``)."""
    if module == "socp":
        return None
    if module in TOP_LEVEL:
        return LAYERS.index(TOP_LEVEL[module])
    return LAYERS.index(module.split(".")[1])


GRAPH = {module: imports_of(module) for module in SOURCES}


def test_every_module_has_a_layer():
    assert len(SOURCES) > 100 and "socp.model.vehicle" in SOURCES and "socp.assemble.csc" in SOURCES
    for module in SOURCES:
        assert module == "socp" or module in TOP_LEVEL or module.split(".")[1] in LAYERS, module


def test_the_walk_sees_function_level_and_type_checking_imports():
    # socp/cli/__init__.py imports the errors inside a function; no module of the package
    # imports under TYPE_CHECKING today, so the walk reads a source written for the test
    assert "socp.errors" in GRAPH["socp.cli"]
    typed = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .signals import passing_times_s\n"
    assert "socp.core.signals" in imports_of("socp.core.result", typed)


def test_no_upward_import():
    upward = sorted((a, b) for a, targets in GRAPH.items() for b in targets
                    if a != "socp" and layer_of(b) is not None and layer_of(b) > layer_of(a)
                    and (a, b) not in KNOWN_EDGES)
    assert not upward, "imports of a higher layer (model < assemble < core < io < apps < cli):\n" + "\n".join(
        f"{a} -> {b}" for a, b in upward)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    graph = {a: {b for b in targets if (a, b) not in KNOWN_EDGES} for a, targets in GRAPH.items()}
    assert not _cycles(graph), f"modules that import each other round a cycle: {_cycles(graph)}"


def test_the_cycle_finder_finds_one():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_known_edges_are_still_there():
    gone = sorted(edge for edge in KNOWN_EDGES if edge[1] not in GRAPH[edge[0]])
    assert not gone, f"drop from KNOWN_EDGES, they no longer stand: {gone}"


# Messages below the command line allowed to name a flag (none: the CLI adds its hints).
KNOWN_FLAGS: set[tuple[str, str]] = set()
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z-]*|\bvalidate-dp\b")


def _raised_texts(module: str) -> list[str]:
    """The string pieces of every ``raise`` in ``module``'s source."""
    tree = ast.parse(SOURCES[module].read_text(encoding="utf-8"))
    return [node.value for r in ast.walk(tree) if isinstance(r, ast.Raise) and r.exc is not None
            for node in ast.walk(r.exc) if isinstance(node, ast.Constant) and isinstance(node.value, str)]


def test_lower_layers_name_no_command_line_flag():
    named = {(module, flag) for module in SOURCES if layer_of(module) is not None and layer_of(module) < LAYERS.index("cli")
             for text in _raised_texts(module) for flag in FLAG.findall(text)}
    assert ("socp.cli.dp", "--n-speed") in {(m, f) for m in SOURCES if m.startswith("socp.cli")
                                           for t in _raised_texts(m) for f in FLAG.findall(t)}  # the walk reads them
    stray = sorted(named - KNOWN_FLAGS)
    assert not stray, f"name the parameter (SocpError(..., option=...)); the CLI adds its flag: {stray}"
    gone = sorted(KNOWN_FLAGS - named)
    assert not gone, f"drop from KNOWN_FLAGS, they no longer stand: {gone}"


# Private names allowed to be imported from another package (none).
KNOWN_PRIVATE: set[tuple[str, str, str]] = set()


def _package_of(module: str) -> str:
    return module if _is_package(module) else module.rsplit(".", 1)[0]


def test_no_private_name_of_another_package():
    private = set()
    for module in SOURCES:
        for node in ast.walk(ast.parse(SOURCES[module].read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom) or node.module == "__future__":
                continue
            target = _resolve(module, node)
            if target not in SOURCES or _package_of(target) == _package_of(module):
                continue  # outside the package, or a module of its own package
            hidden = [part for part in target.split(".") if part.startswith("_") and not part.startswith("__")]
            names = [a.name for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
            private.update((module, target, name) for name in hidden + names)
    stray = sorted(private - KNOWN_PRIVATE)
    assert not stray, f"import only what another package makes public: {stray}"
    gone = sorted(KNOWN_PRIVATE - private)
    assert not gone, f"drop from KNOWN_PRIVATE, they no longer stand: {gone}"
