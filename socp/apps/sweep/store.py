"""A sweep's results on disk and in memory: ``results.csv`` (appended and flushed as each
case finishes, so a restart skips finished cases), ``sweep.json`` (the settings the folder
holds results of, and what produced them: versions, command line, route files with their
SHA-256 (a day file's with the files it names), the base vehicle in file units, one record per invocation), ``results.parquet``,
and the returned table (its helpers, in :mod:`socp.io.tables`, are re-exported here).

Files are written through :mod:`socp.io.atomic`, imported where they are written so that
the application layer does not load the files-and-figures one at import time.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

from ...io.tables import SweepTable, as_records, as_table  # re-exported: the sweep's table helpers live in io
from ...model import InputError

from .cases import RESULT_COLUMNS
from .lock import FolderLock
from .parquet import write_parquet  # noqa: F401 - re-exported: the table as the store writes it

RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
MANIFEST = "sweep.json"
RUNS = "runs"  # sweep.json: one record per invocation (what produced the rows), not compared
_TEXT_PARAMS = {"vehicle"}  # parameters that are not numbers: a vehicle file's name
_FLOAT_COLUMNS = {"fuel_mj", "fuel_l_per_100km", "driving_time_s", "solve_time_s", "assembly_time_s", "cpu_time_s",
                  "hydrogen_kg", "battery_energy_used_kwh", "electricity_kwh", "energy_kwh_per_km", "distance_m",
                  "grid_energy_kwh", "battery_energy_lowest_kwh", "min_charger_kw", "energy_cost_eur_per_100km"}
_BOOL_COLUMNS = {"converged", "verified", "reused"}


def _csv_value(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def _parse(column: str, text: str, params: set[str]):
    if column in ("case_id", "route", "status", "error", "powertrain") or column in _TEXT_PARAMS:
        return text
    if text == "":
        return None
    if column in params or column in _FLOAT_COLUMNS:
        return float(text)
    if column in _BOOL_COLUMNS:
        return text == "True"
    if column == "iterations":
        return int(text)
    return text


class ResultStore:
    """``out/results.csv``: one row per finished case, appended and flushed as it arrives."""

    def __init__(self, out_dir: str | Path, param_keys: list[str], settings: dict, run: dict | None = None):
        self.dir = Path(out_dir)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"output folder '{self.dir}' cannot be created: {exc.strerror or exc}") from None
        self.path = self.dir / RESULTS_CSV
        self._lock = FolderLock(self.dir)
        try:
            self._open(param_keys, settings, run)
        except BaseException:
            self._lock.release()
            raise

    def _open(self, param_keys: list[str], settings: dict, run: dict | None) -> None:
        self._check_manifest(settings, run)
        existing_cols, rows, clean = self._read()
        params = [k for k in existing_cols if k not in RESULT_COLUMNS and k not in ("case_id", "route")]
        params += [k for k in param_keys if k not in params]
        self.columns = ["case_id", "route"] + params + RESULT_COLUMNS
        self.rows: dict[str, dict] = {}
        for row in rows:
            self.rows[row["case_id"]] = row  # a duplicate (not written by us) keeps the last
        if not clean or existing_cols != self.columns or len(self.rows) != len(rows):
            self._rewrite()
        new = not self.path.exists()
        self._file = open(self.path, "a", newline="")
        self._writer = csv.writer(self._file, lineterminator="\n")
        if new:
            self._writer.writerow(self.columns)
            self._sync()

    def _check_manifest(self, settings: dict, run: dict | None) -> None:
        """Refuse a folder of other settings (or whose route files changed since); record
        this invocation (``run``: versions, command line, input files) in its ``runs``."""
        from ...io.atomic import write_text

        path = self.dir / MANIFEST
        runs: list[dict] = []
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except ValueError:
                old = None
            if isinstance(old, dict):
                runs = old.pop(RUNS, None) or []
                diff = [k for k in sorted(set(old) | set(settings)) if old.get(k) != settings.get(k)]
                if diff:
                    k = diff[0]
                    was, now = old.get(k), settings.get(k)
                    if isinstance(was, dict) and isinstance(now, dict):
                        sub = next(f for f in sorted(set(was) | set(now)) if was.get(f) != now.get(f))
                        k, was, now = f"{k}.{sub}", was.get(sub), now.get(sub)
                    raise InputError(
                        f"{self.dir} holds results of a sweep with other settings ({k}: {was!r} there, "
                        f"{now!r} now); use another output folder or the same settings")
                if run is not None:
                    self._check_routes(runs, run)
        if run is not None:
            runs = [*runs, run]
        write_text(path, json.dumps({**settings, RUNS: runs}, indent=2, sort_keys=True) + "\n")

    def _check_routes(self, runs: list[dict], run: dict) -> None:
        """Refuse a route file, or a file a day file names, whose SHA-256 differs from the
        latest one recorded for it."""
        before, named = {}, {}
        for r in runs:  # the latest hash of each route file, and of each file a day names
            for x in r.get("routes", []):
                before[x["label"]] = x.get("sha256")
                named.update({(x["label"], f["file"]): f.get("sha256") for f in x.get("files", [])})
        for x in run.get("routes", []):
            checks = [(f"route '{x['label']}'", before.get(x["label"]), x.get("sha256"))]
            checks += [(f"file {f['file']} of day '{x['label']}'", named.get((x["label"], f["file"])), f.get("sha256"))
                       for f in x.get("files", [])]
            for what, was, now in checks:
                if was and now and was != now:
                    raise InputError(
                        f"{self.dir}: {what} changed since its results there were computed (sha256 "
                        f"{was[:12]}... there, {now[:12]}... now); use another output folder")

    def _read(self) -> tuple[list[str], list[dict], bool]:
        if not self.path.exists():
            return [], [], True
        raw = self.path.read_bytes()
        clean = raw.endswith(b"\n") or raw == b""
        if not clean:  # a row cut off by a kill: drop it, the case runs again
            raw = raw[: raw.rfind(b"\n") + 1]
        lines = raw.decode().splitlines()
        if not lines:
            return [], [], clean
        reader = csv.reader(lines)
        header = next(reader)
        params = {k for k in header if k not in RESULT_COLUMNS and k not in ("case_id", "route")}
        rows = []
        for fields in reader:
            if len(fields) != len(header):
                clean = False
                continue
            try:
                rows.append({c: _parse(c, v, params) for c, v in zip(header, fields)})
            except ValueError:
                clean = False
        return header, rows, clean

    def _rewrite(self) -> None:
        from ...io.atomic import write_text

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in self.rows.values():
            w.writerow([_csv_value(row.get(c)) for c in self.columns])
        write_text(self.path, buf.getvalue())

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict) -> None:
        self._writer.writerow([_csv_value(row.get(c)) for c in self.columns])
        self._sync()
        self.rows[row["case_id"]] = row

    def close(self) -> None:
        self._file.close()
        self._lock.release()


__all__ = ["MANIFEST", "RESULTS_CSV", "RESULTS_PARQUET", "ResultStore", "SweepTable", "as_records", "as_table", "write_parquet"]
