"""``obsgraph`` command-line entry point.

Each command group lives in its own module exposing ``register(subparsers)``; this module only
assembles them and turns errors into a one-line message: library errors exit with status 2, an
operating-system error (a read-only or full disk, a file that vanished) with status 1, never with
a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from obsgraph import __version__
from obsgraph.core.errors import ObsGraphError

__all__ = ["main", "build_parser"]

#: Modules that contribute sub-commands, in the order they appear in ``--help``.
COMMAND_MODULES: tuple[str, ...] = ("obsgraph.cli.sim", "obsgraph.cli.graph", "obsgraph.cli.bench", "obsgraph.cli.ask", "obsgraph.cli.demo")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every registered sub-command."""
    parser = argparse.ArgumentParser(prog="obsgraph", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"obsgraph {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 1
    try:
        return int(args.handler(args) or 0)
    except ObsGraphError as exc:
        print(f"obsgraph: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"obsgraph: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("obsgraph: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
