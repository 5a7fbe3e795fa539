"""Reading TOML input files and checking their keys, shared by routes, vehicles, sweeps."""

from __future__ import annotations

import difflib
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from .errors import InputError


def read_toml(path: str | Path, what: str) -> dict:
    """Parse ``path``; a missing file or bad TOML is an InputError naming the file."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: {what} file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a {what} file") from None
    except PermissionError:
        raise InputError(f"{path}: {what} file not readable (permission denied)") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None


def did_you_mean(word: str, known, listing: str = "known keys") -> str:
    """The hint after an unknown name: the closest known one, or the list of them all."""
    known = sorted(known)
    close = difflib.get_close_matches(str(word), known, n=1)
    return f"; did you mean '{close[0]}'?" if close else f"; {listing}: {', '.join(known)}"


def unknown_key_error(key: str, known, where: str) -> InputError:
    """The error for an unknown key, suggesting the closest known one."""
    return InputError(f"{where}: unknown key '{key}'{did_you_mean(key, known)}")


def vehicle_keys(data: dict, known, where: str) -> dict:
    """The vehicle of a vehicle file: its top-level keys, or its ``[vehicle]`` table (as a
    sweep or sizing file writes it; other top-level keys are then not the vehicle's). Vehicle
    keys (``known``) in both places are an error: which of the two was meant is not ours to
    guess, and a key given twice names itself."""
    table = data.get("vehicle")
    if not isinstance(table, dict):
        return data
    top = [key for key in data if key in known]
    twice = [key for key in top if key in table]
    if twice:
        key = twice[0]
        raise InputError(f"{where}: {key} is given twice, at the top ({data[key]!r}) and under [vehicle] "
                         f"({table[key]!r}); keep one")
    if top:
        raise InputError(f"{where}: vehicle keys at the top ({', '.join(top)}) and under [vehicle]; "
                         "give them in one place")
    return table


def check_keys(data: dict, known, where: str) -> None:
    for key in data:
        if key not in known:
            raise unknown_key_error(key, known, where)


__all__ = ["check_keys", "did_you_mean", "read_toml", "tomllib", "unknown_key_error", "vehicle_keys"]
