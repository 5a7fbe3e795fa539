"""The layers model < assemble < core < io < apps < cli: a module imports only from its own
layer and those below, lazy imports inside functions included (read from the source, so an
import on a path no test takes is judged too)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ORDER = ["model", "assemble", "core", "io", "apps", "cli"]
FOLDERS = {"model": ROOT / "model", "assemble": ROOT / "assemble", **{n: ROOT / "socp" / n for n in ORDER[2:]}}


def _imported(path: Path, package: list[str]):
    """(line, absolute module name) of every import in ``path`` that names socp."""
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            name = ".".join(base + ([node.module] if node.module else []))
            names = [name] if node.module else [f"{name}.{a.name}" for a in node.names]
            for n in names:
                yield node.lineno, n
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name


def test_no_module_imports_a_higher_layer():
    bad = []
    for layer, folder in FOLDERS.items():
        rank = ORDER.index(layer)
        for path in folder.rglob("*.py"):
            package = ["socp", layer, *path.relative_to(folder).parent.parts]  # an __init__'s: its folder
            for line, name in _imported(path, package):
                parts = name.split(".")
                if parts[0] != "socp" or len(parts) < 2 or parts[1] not in ORDER:
                    continue
                if ORDER.index(parts[1]) > rank:
                    bad.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert bad == [], "\n".join(bad)


def test_the_check_sees_a_violation(tmp_path):
    """The reader resolves relative imports, lazy ones included."""
    f = tmp_path / "m.py"
    f.write_text("def g():\n    from ..apps.sweep import store\n")
    assert list(_imported(f, ["socp", "io"])) == [(2, "socp.apps.sweep")]
