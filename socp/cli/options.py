"""Options that several sub-commands share word for word, as argparse parent parsers, and
what the commands make of them.

An option whose default or help text differs between commands stays with its command."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..defaults import DEFAULT_DS_M, DEFAULT_EPS_MPS


def solve_options() -> argparse.ArgumentParser:
    """``--ds``, ``--out``, ``--max-iter``, ``--cycle-format`` of ``socp run`` and ``socp filter``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--ds", type=float, default=DEFAULT_DS_M, help=f"node spacing in metres (default {DEFAULT_DS_M:g})")
    p.add_argument("--out", default="socp-out",
                   help="output folder (default ./socp-out); socp's files of an earlier run there are replaced or removed")
    p.add_argument("--max-iter", type=int, default=20, help="maximum SCP iterations (default 20)")
    p.add_argument("--cycle-format", choices=("socp", "fastsim"), default="socp",
                   help="fastsim: also write the 1 Hz cycle as cycle_fastsim.csv (FASTSim 3: "
                        "time_seconds,speed_meters_per_second,grade) and cycle_fastsim2.csv (FASTSim 2's columns)")
    return p


def eps_option() -> argparse.ArgumentParser:
    """``--eps`` of every command that runs the SCP (``run``, ``filter``, ``day``, ``export``)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--eps", type=float, default=DEFAULT_EPS_MPS,
                   help=f"SCP stopping tolerance, eq. (25), m/s (default {DEFAULT_EPS_MPS:g})")
    return p


def vehicle_option() -> argparse.ArgumentParser:
    """``--vehicle`` of ``socp run``, ``socp filter`` and ``socp validate-dp``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--vehicle", metavar="FILE",
                   help="vehicle TOML file (any subset of the parameters; the rest default), "
                        "or a summary.json: the vehicle that result was solved for")
    return p


def quiet_option() -> argparse.ArgumentParser:
    """``--quiet`` of the commands that show a progress line."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--quiet", action="store_true",
                   help="no progress line on stderr (it is shown only when stderr is a terminal)")
    return p


def check_solve_numbers(args) -> None:
    """``--ds``, ``--eps`` and ``--max-iter`` as the solver needs them, checked before any
    file is read: the solver would refuse them only after seconds of set-up, in its own words."""
    from ..model import InputError

    for option, value, unit in (("--ds", args.ds, "m"), ("--eps", getattr(args, "eps", 1.0), "m/s")):
        if not (value > 0 and math.isfinite(value)):  # nan fails both
            raise InputError(f"{option} must be a number > 0 ({unit}), got {value:g}")
    if args.max_iter < 1:
        raise InputError(f"--max-iter must be an integer >= 1 (SCP iterations), got {args.max_iter}")


def check_workers(workers: int | None) -> None:
    """``--workers`` of ``socp sweep`` and ``socp size``: a count of processes, 0 for this one."""
    from ..model import InputError

    if workers is not None and workers < 0:
        raise InputError(f"--workers must be an integer >= 0 (0: this process), got {workers}")


def load_vehicle_option(path: str | None):
    """The vehicle of ``--vehicle``: a TOML file, a summary.json, or the default bus."""
    from ..model import Vehicle, load_vehicle

    if path is None:
        return Vehicle()
    if Path(path).suffix.lower() == ".json":
        from ..io.provenance import vehicle_from_summary

        return vehicle_from_summary(path)
    return load_vehicle(path)


def provenance(args, vehicle, **inputs) -> dict:
    """What a summary records of its making: ``"vehicle"`` (every parameter in file units)
    and ``"produced_by"`` (versions, command line, ``--vehicle`` file and ``inputs``)."""
    from ..io.provenance import file_record, produced_by, vehicle_file_values

    vehicle_file = None if args.vehicle is None else file_record(args.vehicle)
    return {"vehicle": vehicle_file_values(vehicle),
            "produced_by": produced_by(args.argv, vehicle_file=vehicle_file, **inputs)}


__all__ = ["check_solve_numbers", "check_workers", "eps_option", "load_vehicle_option", "provenance", "quiet_option",
           "solve_options", "vehicle_option"]
