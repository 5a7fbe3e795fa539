"""What the sweep file and the sizing file share: their list of routes and of day files,
and the base vehicle they name, read the same way (paths relative to the file)."""

from __future__ import annotations

from pathlib import Path

from ..model import InputError, vehicle_from_mapping


def string_list(data: dict, key: str, path: Path, what: str) -> list[str] | None:
    """``data[key]`` as a non-empty list of strings (a single string is a list of one);
    None when absent."""
    if key not in data:
        return None
    value = [data[key]] if isinstance(data[key], str) else data[key]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise InputError(f"{path}: '{key}' must be a non-empty list of strings ({what}), got {data[key]!r}")
    return value


def routes_and_days(data: dict, path: Path) -> dict:
    """The file's ``routes`` and ``days`` (at least one of them) as keyword arguments."""
    routes = string_list(data, "routes", path, "bundled cycle or line names, cycle CSV or route TOML paths")
    days = string_list(data, "days", path, "day files")
    if routes is None and days is None:
        raise InputError(f"{path}: 'routes' is missing (bundled cycle names, cycle CSV or route TOML paths; or "
                         f"days = [...], day files)")
    out = {"routes": routes or [], "base_dir": path.resolve().parent}
    if days is not None:
        out["days"] = days
    return out


def file_vehicle(value, path: Path):
    """A file's ``vehicle``: a vehicle file's name (relative to ``path``'s folder), a
    [vehicle] table, or absent (None)."""
    if value is None:
        return None
    if isinstance(value, str):
        vpath = Path(value).expanduser()
        return vpath if vpath.is_absolute() else path.resolve().parent / vpath
    if isinstance(value, dict):
        return vehicle_from_mapping(value, where=f"{path} [vehicle]")
    raise InputError(f"{path}: vehicle must be a file name or a [vehicle] table, got {value!r}")


__all__ = ["file_vehicle", "routes_and_days", "string_list"]
