"""Path containment: file names read from input data must stay inside the folder they belong to.

Recorded episodes and saved graphs name their files in text (``rgb.txt``, ``episode.json``,
``graph.json``) or hold them in a folder. A name such as ``/etc/passwd`` or ``../../x.png``, or
a symbolic link pointing elsewhere, would make a reader open a file outside that folder.
:func:`contained_path` is the one check every reader uses before it opens such a file;
:func:`relative_name` is its lexical part, for a name checked before the folder it will be looked
up in is known (a question file naming its episode folder).
"""

from __future__ import annotations

import os
from pathlib import Path, PurePosixPath, PureWindowsPath

from obsgraph.core.errors import FormatError

__all__ = ["contained_path", "relative_name"]


def _check_not_absolute(text: str, what: str, root: Path | None) -> None:
    """Refuse an empty name, one with NUL, and an absolute one (the messages name ``root`` if given)."""
    if not text or "\x00" in text:
        raise FormatError(f"{what} entry {text!r} is not a file name" + ("" if root is None else f" (in {root})"))
    if PurePosixPath(text).is_absolute() or PureWindowsPath(text).is_absolute() or PureWindowsPath(text).drive:
        raise FormatError(
            f"{what} entry {text!r} is an absolute path; entries must be relative"
            + ("" if root is None else f" to {root}")
        )


def relative_name(name: str | os.PathLike[str], what: str) -> str:
    """``name`` checked to be a relative name that cannot leave the folder it is looked up in,
    whatever that folder: not empty, no NUL, not absolute (POSIX or Windows style, no drive) and
    no ``..`` part (split at ``/`` or ``\\``). Symbolic links are for :func:`contained_path` to
    check once the folder is known.

    >>> relative_name("hm3d-v0/000-hm3d-BFRyYbPCCPE", "episode_history")
    'hm3d-v0/000-hm3d-BFRyYbPCCPE'
    >>> try:
    ...     relative_name("hm3d-v0/../../etc", "episode_history")
    ... except FormatError:
    ...     print("refused")
    refused

    Raises:
        FormatError: ``name`` is empty, holds NUL, is absolute or has a ``..`` part.
    """
    text = os.fspath(name)
    _check_not_absolute(text, what, None)
    if ".." in PurePosixPath(text).parts or ".." in PureWindowsPath(text).parts:
        raise FormatError(f"{what} entry {text!r} has a '..' part; entries must stay inside their folder")
    return text


def contained_path(root: str | os.PathLike[str], name: str | os.PathLike[str], what: str) -> Path:
    """``root / name``, checked to stay inside ``root`` once symbolic links are resolved.

    The check is lexical and on the resolved path (``Path.resolve(strict=False)``, so a missing
    file is not an error here; the caller reports it when it opens the file). It does not
    look at whether a path outside ``root`` exists, and its message does not say.

    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> contained_path(root, "rgb/1.png", "rgb") == root / "rgb" / "1.png"
    True
    >>> try:
    ...     contained_path(root, "../x.png", "rgb")
    ... except FormatError:
    ...     print("refused")
    refused

    Args:
        root: the folder the file must lie in.
        name: the file's name as the input gives it, relative to ``root``.
        what: what the entry is (e.g. ``"rgb.txt: rgb"``), for the error message.

    Returns:
        ``root / name`` as given (not resolved), so messages keep the user's spelling.

    Raises:
        FormatError: ``name`` is empty or absolute (POSIX or Windows style), or the resolved
            path lies outside the resolved ``root`` (through ``..`` or a symbolic link).
    """
    text = os.fspath(name)
    root_path = Path(root)
    _check_not_absolute(text, what, root_path)
    path = root_path / text
    try:
        inside = path.resolve(strict=False).is_relative_to(root_path.resolve(strict=False))
    except (OSError, RuntimeError, ValueError):  # a symlink loop, or a name the OS refuses
        inside = False
    if not inside:
        raise FormatError(f"{what} entry {text!r} leaves the folder {root_path}; entries must stay inside it")
    return path
