"""``obsgraph`` command-line entry point.

Each command group lives in its own module exposing ``register(subparsers)``; this module only
assembles them and turns errors into a one-line message on stderr, never a traceback, with an
exit status that tells a usage error from a run failure:

==========  ===================================================================================
status      cause
==========  ===================================================================================
0           success
1           a run failure: any library error other than :class:`~obsgraph.core.errors.ConfigError`
            (bad input data such as a :class:`~obsgraph.core.errors.FormatError`, a missing node,
            a navigation or LLM failure, an optional extra that is not installed:
            :class:`~obsgraph.core.errors.BackendUnavailable`), or an operating-system error (a
            read-only or full disk, a file that vanished)
2           a usage error: a command line argparse refuses, no command given (the help is
            printed), or a :class:`~obsgraph.core.errors.ConfigError` (a bad flag value or
            combination of flags)
130         interrupted (Ctrl-C)
==========  ===================================================================================

A command's ``--out`` is checked for writability before the command runs (:func:`check_writable`),
and so is the file of a ``--rerun FILE.rrd`` (:func:`add_rerun_option`, :func:`check_writable_file`),
so a build or a benchmark is not lost to an output it cannot write.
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
from obsgraph.cli.options import parse_command_line
from obsgraph.core.errors import ConfigError, ObsGraphError

__all__ = [
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_USAGE",
    "RERUN_SUFFIX",
    "add_rerun_option",
    "build_parser",
    "check_writable",
    "check_writable_file",
    "main",
]

#: Exit status of a run failure: bad data, a failed backend or call, an operating-system error.
EXIT_FAILURE = 1
#: Exit status of a usage error: argparse's for a command line it refuses, also given for a
#: :class:`ConfigError` and for a missing command.
EXIT_USAGE = 2
#: Exit status after Ctrl-C (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 130

#: What ``obsgraph --help`` says the program is.
_DESCRIPTION = (
    "ObsGraph: observation-centric hierarchical scene graphs (room, view, object) for embodied question "
    "answering, with an embedded simulator, benchmarks and an offline reasoner."
)
#: What ``obsgraph --help`` says after the commands.
_EPILOG = (
    "Each command's --help lists its options and their defaults; a command with settings also reads them "
    "from --config FILE.toml. Exit status: 0 success, 1 a run failure, 2 a usage error, 130 interrupted."
)

#: Modules that contribute sub-commands, in the order they appear in ``--help``.
COMMAND_MODULES: tuple[str, ...] = (
    "obsgraph.cli.sim",
    "obsgraph.cli.graph",
    "obsgraph.cli.export",
    "obsgraph.cli.bench",
    "obsgraph.cli.ask",
    "obsgraph.cli.demo",
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every registered sub-command."""
    parser = argparse.ArgumentParser(prog="obsgraph", description=_DESCRIPTION, epilog=_EPILOG)
    parser.add_argument("--version", action="version", version=f"obsgraph {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


#: The file suffix of a ``--rerun`` recording (the Rerun viewer recognises its files by it).
RERUN_SUFFIX = ".rrd"


def check_writable(out: Path) -> None:
    """Fail before any work when ``out`` (a folder, or a file such as ``house.json``) cannot be
    written: the nearest existing folder on its way must take a new file. The error is the
    operating system's (exit status 1), raised now rather than after a build or a benchmark."""
    _check_folder_takes_files(out.parent if out.suffix else out)


def check_writable_file(path: Path) -> None:
    """Fail before any work when the file ``path`` cannot be written: it must not be a folder,
    and the nearest existing folder on its way must take a new file (:func:`check_writable`;
    exit status 1)."""
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "a folder, not a file that can be written", str(path))
    _check_folder_takes_files(path.parent)


def _check_folder_takes_files(folder: Path) -> None:
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "not a folder, so nothing can be written under it", str(folder))
    with tempfile.TemporaryFile(dir=folder):
        pass


def _rrd_file(text: str) -> Path:
    path = Path(text)
    if path.suffix != RERUN_SUFFIX:
        raise argparse.ArgumentTypeError(f"a Rerun recording is a {RERUN_SUFFIX} file, got {text!r}")
    return path


def add_rerun_option(parser: argparse.ArgumentParser, what: str) -> None:
    """Add ``--rerun FILE.rrd`` (``args.rerun``, default None): also write a Rerun recording of
    ``what`` there. A name without the ``.rrd`` suffix is a usage error; :func:`main` checks
    that the file can be written before the command runs."""
    parser.add_argument(
        "--rerun",
        type=_rrd_file,
        default=None,
        metavar="FILE.rrd",
        help=f"also write a Rerun recording of {what} to FILE.rrd (default: none); open it with "
        "'rerun FILE.rrd' (needs pip install 'obsgraph[viz]')",
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit status (module doc: 0, 1, 2 or 130).

    A command line argparse refuses exits with status 2 from within ``parse_args``
    (:class:`SystemExit`), as argparse does; so does a ``--config`` file that cannot be used
    (:mod:`obsgraph.cli.options`), with a one-line message.
    """
    try:
        parser, args = parse_command_line(build_parser, argv)
    except ConfigError as exc:
        print(f"obsgraph: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if getattr(args, "handler", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        out = getattr(args, "out", None)
        if isinstance(out, Path):
            check_writable(out)
        recording = getattr(args, "rerun", None)
        if isinstance(recording, Path):
            check_writable_file(recording)
        return int(args.handler(args) or 0)
    except ConfigError as exc:
        print(f"obsgraph: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ObsGraphError as exc:
        print(f"obsgraph: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"obsgraph: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("obsgraph: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
