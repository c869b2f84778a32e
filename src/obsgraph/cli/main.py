"""``obsgraph`` command-line entry point.

Each command group lives in its own module exposing ``register(subparsers)``; this module only
assembles them and turns errors into a one-line message: library errors exit with status 2, an
operating-system error (a read-only or full disk, a file that vanished) with status 1, never with
a traceback. A command's ``--out`` is checked for writability before the command runs
(:func:`check_writable`), so a build or a benchmark is not lost to an output it cannot write.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from obsgraph import __version__
from obsgraph.core.errors import ObsGraphError

__all__ = ["build_parser", "check_writable", "main"]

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


def check_writable(out: Path) -> None:
    """Fail before any work when ``out`` (a folder, or a file such as ``house.json``) cannot be
    written: the nearest existing folder on its way must take a new file. The error is the
    operating system's (exit status 1), raised now rather than after a build or a benchmark."""
    folder = out.parent if out.suffix else out
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "not a folder, so nothing can be written under it", str(folder))
    with tempfile.TemporaryFile(dir=folder):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 1
    try:
        out = getattr(args, "out", None)
        if isinstance(out, Path):
            check_writable(out)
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
