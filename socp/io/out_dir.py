"""Output folders: which command's files a folder holds, and whether it can take ours.

One folder holds the outputs of one family of commands. ``socp run``, ``socp filter`` and
``socp day`` are one family (a run replaces an earlier run's files, :mod:`socp.io.outputs`,
and a day's, :mod:`socp.io.day`: its summary.json is as much a run's); a sweep
and a sizing are each their own (``validate-dp`` writes no files). A command refuses a
folder that holds any file another family names as its own, so their files never mix.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..model import InputError

from .file_names import RUN_FILES, SIZE_FILES, SWEEP_FILES


def families() -> dict[str, tuple[str, tuple[str, ...]]]:
    """Family -> (how a message names its files, the file names it writes)."""
    return {"run": ("the files of a socp run", RUN_FILES),  # run, filter and day (day.csv, day.png, charging.csv)
            "sweep": ("a sweep's results", SWEEP_FILES),
            "size": ("a sizing's results", SIZE_FILES)}


def _probe(path: Path, where: str) -> None:
    """Create the folder (and its missing parents) and a file in it, then remove them all:
    what ``os.access`` cannot tell (a root user, /proc, a read-only mount) shows here."""
    missing = []
    p = path.absolute()
    while not p.exists():
        missing.append(p)
        p = p.parent
    created = []
    try:
        for folder in reversed(missing):
            try:
                folder.mkdir()
            except OSError as exc:
                raise InputError(f"{where} cannot be created: the system refuses a folder in '{folder.parent}' "
                                 f"({exc.strerror or exc})") from None
            created.append(folder)
        try:
            fd, tmp = tempfile.mkstemp(dir=path, prefix=".socp-probe-")
            os.close(fd)
            os.unlink(tmp)
        except OSError as exc:
            raise InputError(f"{where} is not writable ({exc.strerror or exc})") from None
    finally:
        for folder in reversed(created):
            try:
                folder.rmdir()
            except OSError:
                pass


def check_out_dir(path: str | Path, writes: str = "run") -> Path:
    """Refuse, before any solving, an output folder that cannot hold the files: a path that
    is a file, that cannot be created or written, or a folder that holds the outputs of
    another family (``writes``: ``"run"`` for run and filter, ``"sweep"``, ``"size"``).
    Leaves nothing behind (a missing folder is created and removed again to try it)."""
    table = families()
    if writes not in table:
        raise InputError(f"writes must be one of {', '.join(table)}, got {writes!r}")
    path = Path(path)
    where = f"output folder '{path}'"
    if path.exists():
        if not path.is_dir():
            raise InputError(f"{where} is an existing file; give a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise InputError(f"{where} is not writable")
        for family, (theirs, names) in table.items():
            found = [name for name in names if family != writes and (path / name).exists()]
            if found:
                raise InputError(f"{where} holds {theirs} ({', '.join(found)}); use another folder")
    else:
        parent = path.absolute().parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise InputError(f"{where} cannot be created: '{parent}' is a file")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise InputError(f"{where} cannot be created: '{parent}' is not writable")
    _probe(path, where)
    return path


__all__ = ["SIZE_FILES", "check_out_dir", "families"]
