"""What produced a result, written beside it so it can be reproduced: the versions, the
command line, every input file with the SHA-256 of its content, the vehicle in the units
of the vehicle file, and the settings; and the vehicle read back from such a summary.

``summary.json`` carries ``"vehicle"`` (every parameter, file keys and units) and
``"produced_by"``; a sweep's ``sweep.json`` one such record per invocation (``"runs"``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import shlex
from importlib import metadata
from pathlib import Path

from ..model import InputError, Vehicle, vehicle_from_mapping

from .. import __version__


def file_sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_record(path: str | Path, **extra) -> dict:
    """``{"file": absolute path, "sha256": ..., **extra}``."""
    path = Path(path)
    return {**extra, "file": str(path.resolve()), "sha256": file_sha256(path)}


def vehicle_file_values(vehicle: Vehicle) -> dict:
    """Every parameter under its vehicle-file key, in the file's units, as
    :meth:`Vehicle.file_keys` gives them (sizes apart; a charge left to its default out).
    JSON has no infinity: an unbounded deceleration limit is the string ``"inf"``."""
    return {key: str(value) if isinstance(value, float) and not math.isfinite(value) else value
            for key, value in vehicle.file_keys().items()}


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def produced_by(argv: list[str] | None = None, **inputs) -> dict:
    """Versions, the command line (``argv`` without the program name; ``None`` for a call
    from Python), the working folder its relative paths refer to, and ``inputs``."""
    return {
        "socp": __version__, "clarabel": _version("clarabel"), "numpy": _version("numpy"),
        "python": platform.python_version(),
        "command": None if argv is None else shlex.join(["socp", *argv]), "cwd": os.getcwd(),
        **inputs,
    }


def vehicle_from_summary(path: str | Path) -> Vehicle:
    """The vehicle a ``summary.json`` of ``socp run`` or ``socp filter`` was solved for (its
    ``"vehicle"`` object); errors name the file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise InputError(f"{path}: vehicle file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a vehicle file") from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: not a valid JSON file: {exc}") from None
    if isinstance(data, dict) and "format" in data and "runs" in data:
        raise InputError(f"{path}: a sweep's settings file; its cases are the vehicle of 'runs' changed by the "
                         "parameters of each results.csv row")
    values = data.get("vehicle") if isinstance(data, dict) else None
    if not isinstance(values, dict):
        raise InputError(f"{path}: no \"vehicle\" object (a summary.json of socp run or socp filter has one)")
    for key, value in values.items():
        if isinstance(value, str) and value.lstrip("+-").lower() in ("inf", "infinity"):  # JSON has no infinity
            values[key] = float(value)
    return vehicle_from_mapping(values, where=f"{path}: vehicle")


__all__ = ["file_record", "file_sha256", "produced_by", "vehicle_file_values", "vehicle_from_summary"]
