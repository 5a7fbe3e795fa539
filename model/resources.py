"""Where the data shipped with the package lives: bundled route files and driving cycles.

Located through the package's resources (``socp.model``), not through paths of the
source tree, so they are found wherever the package is installed."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def _folder(name: str) -> Path:
    return Path(str(resources.files(__package__) / name))


def bundled_lines() -> dict[str, Path]:
    """Name -> path of every route file shipped with the package (``lines/*.toml``)."""
    return {p.stem: p for p in sorted(_folder("lines").glob("*.toml"))}


def bundled_cycles() -> dict[str, Path]:
    """Name -> path of every cycle shipped with the package (provenance: ``cycles/PROVENANCE.md``)."""
    return {p.stem: p for p in sorted(_folder("cycles").glob("*.csv"))}


def line_path(name: str) -> Path:
    """The bundled route file ``name`` (e.g. ``"example_line"``, ``"dp_line"``)."""
    return bundled_lines()[name]
