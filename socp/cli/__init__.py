"""Command line: ``socp run``, ``socp filter``, ``socp cycles``, ``socp sweep``,
``socp validate-dp`` (see ``socp --help``); one module per sub-command.

A thin layer over the public API: errors of the package become a one-line message and
exit code 1; a result that is not converged and verified exits with 2. Each sub-command
module imports what it runs only when it runs, so ``--help`` stays fast."""

from __future__ import annotations

import argparse
import sys

from .._version import __version__
from ..errors import InputError, SocpError
from . import cycles, dp, filter as filter_cmd, run, sweep

_COMMANDS = (run, filter_cmd, cycles, sweep, dp)  # in the order ``socp --help`` lists them


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="socp", description="Filter driving cycles for electrified vehicles by convex optimisation.")
    p.add_argument("--version", action="version", version=f"socp {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for command in _COMMANDS:
        command.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return args.func(args)
    except (InputError, SocpError) as exc:
        print(f"socp: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("socp: interrupted", file=sys.stderr)
        return 130


__all__ = ["main"]
