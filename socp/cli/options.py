"""Options that several sub-commands share word for word, as argparse parent parsers.

An option whose default or help text differs between commands stays with its command."""

from __future__ import annotations

import argparse


def solve_options() -> argparse.ArgumentParser:
    """``--ds``, ``--out``, ``--max-iter`` of ``socp run`` and ``socp filter``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--ds", type=float, default=10.0, help="node spacing in metres (default 10)")
    p.add_argument("--out", default="socp-out", help="output directory (default ./socp-out)")
    p.add_argument("--max-iter", type=int, default=20, help="maximum SCP iterations (default 20)")
    return p


def vehicle_option() -> argparse.ArgumentParser:
    """``--vehicle`` of ``socp run`` and ``socp validate-dp``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--vehicle", help="vehicle TOML file (any subset of the parameters; the rest default)")
    return p


__all__ = ["solve_options", "vehicle_option"]
