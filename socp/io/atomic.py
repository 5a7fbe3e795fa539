"""Every file the package writes whole goes through here: a temporary file beside the
target, renamed over it once complete (``os.replace``), so a reader or a kill never sees
half a file. (A sweep's ``results.csv`` is appended to row by row instead, and a row cut
off by a kill is dropped when the sweep resumes: :mod:`socp.apps.sweep.store`.)"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def open_atomic(path: str | Path, mode: str = "w"):
    """A file object (text ``"w"`` or binary ``"wb"``) whose content replaces ``path`` when
    the block ends without an error; on an error the temporary file is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    umask = os.umask(0)  # mkstemp makes the file 0600: give it the permissions open() would
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"newline": ""})) as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> None:
    with open_atomic(path, "w") as f:
        f.write(text)


def save_figure(fig, path: str | Path, dpi: int = 110) -> None:
    """Write a :class:`matplotlib.figure.Figure` as PNG."""
    with open_atomic(path, "wb") as f:
        fig.savefig(f, format="png", dpi=dpi)


__all__ = ["open_atomic", "save_figure", "write_text"]
