"""What files a block of code opens, from Python's audit events, for the "never reads outside its
folder" checks of the readers.

Audit hooks cannot be removed, so this module installs one hook when it is first imported (once
per test session); it costs one list test per audit event while nothing records. Inside
:func:`recording_opens` it records the path of every ``open`` event (``open()``, ``io.open``,
``os.open``, ``Path.read_text``, PIL, NumPy: every way Python opens a file) and of every directory
listing (``os.listdir``, ``os.scandir``: ``Path.iterdir``, ``glob``).

Which recorded paths are allowed (:func:`paths_outside`): the check is about the data, so an opened
path is fine when, once symbolic links are resolved,

1. it lies inside the dataset folder; or
2. it lies outside the sandbox (the temporary folder that holds the dataset and the decoy files a
   damaged dataset points at) and inside an import root: ``sys.prefix``, ``sys.base_prefix``,
   ``sys.exec_prefix``, the site-packages folders, or an absolute directory on ``sys.path`` (the
   editable source tree, the test folders). These are the modules and package data a lazy
   import or PIL's first use of an image plugin read.

Everything else is a violation: a decoy next to the dataset, the clean template it was copied
from, any other file under the sandbox, or a file elsewhere such as ``/etc/passwd``. The sandbox
must not lie inside an import root (:func:`paths_outside` refuses one that does), so no decoy is
ever excused by rule 2.
"""

from __future__ import annotations

import os
import site
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["import_roots", "paths_outside", "recording_opens"]

#: The audit events whose first argument is a path the code reads.
_EVENTS = frozenset({"open", "os.listdir", "os.scandir"})
#: The recorders of the :func:`recording_opens` blocks now running (innermost last).
_recorders: list[list[str]] = []


def _hook(event: str, args: tuple[object, ...]) -> None:
    if not _recorders or event not in _EVENTS or not args:
        return
    path = args[0]
    if isinstance(path, (str, bytes, os.PathLike)):  # not a file descriptor, not None (the cwd)
        _recorders[-1].append(os.path.abspath(os.fsdecode(path)))


sys.addaudithook(_hook)


@contextmanager
def recording_opens() -> Iterator[list[str]]:
    """Record the absolute path of every file opened and folder listed inside the block (as
    given, not resolved: resolve them with :func:`paths_outside` while the files still exist)."""
    opened: list[str] = []
    _recorders.append(opened)
    try:
        yield opened
    finally:
        _recorders.remove(opened)


def import_roots() -> tuple[Path, ...]:
    """The resolved folders rule 2 of the module doc allows (imports and package data)."""
    roots = {sys.prefix, sys.base_prefix, sys.exec_prefix, *site.getsitepackages(), site.getusersitepackages()}
    roots |= {entry for entry in sys.path if os.path.isabs(entry) and os.path.isdir(entry)}
    return tuple(sorted({Path(root).resolve() for root in roots}))


def paths_outside(opened: list[str], dataset: Path, sandbox: Path) -> list[str]:
    """The recorded paths that break the rules of the module doc, resolved; empty when all is well.

    Raises:
        AssertionError: ``sandbox`` lies inside an import root, or ``dataset`` outside ``sandbox``.
    """
    dataset, sandbox = dataset.resolve(), sandbox.resolve()
    roots = import_roots()
    assert not any(sandbox.is_relative_to(root) for root in roots), f"{sandbox} lies inside an import root"
    assert dataset.is_relative_to(sandbox), f"{dataset} is not inside the sandbox {sandbox}"
    bad = []
    for raw in opened:
        try:
            path = Path(raw).resolve()
        except (OSError, RuntimeError):  # a symbolic-link loop: it leads nowhere readable
            continue
        if path.is_relative_to(dataset):
            continue
        if not path.is_relative_to(sandbox) and any(path.is_relative_to(root) for root in roots):
            continue
        bad.append(f"{raw} -> {path}")
    return bad
