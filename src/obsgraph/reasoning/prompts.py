"""Prompts as files (DESIGN §1.7): loading, named-placeholder rendering and content hashes.

Every prompt of the loop is one Markdown file in the package's ``prompts/`` folder (or in a
folder given by the caller). A file starts with a header comment, ``<!-- ... -->``, that says what
the prompt is for, which placeholders it has and which JSON reply it expects; the header is for
readers and is never sent. The rest is the template: ``{name}`` marks a placeholder (a Python
identifier), ``{{`` and ``}}`` are literal braces (as in JSON examples).

:func:`load_prompt` reads one file into a :class:`Prompt`; :meth:`Prompt.render` fills it, and
raises :class:`~obsgraph.core.errors.ConfigError` when a value is missing or one is given that the
template does not use. :attr:`Prompt.sha256` hashes the whole file (header included), so a result
records exactly which prompt text produced it.

>>> prompt = load_prompt("select_rooms")
>>> sorted(prompt.placeholders)
['k', 'rooms', 'task_kind', 'task_text']
>>> len(prompt.sha256)
64
"""

from __future__ import annotations

import hashlib
import re
import string
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from obsgraph.core.errors import ConfigError, FormatError

__all__ = ["PROMPT_SUFFIX", "Prompt", "list_prompts", "load_prompt", "parse_prompt"]

#: The file suffix of a prompt.
PROMPT_SUFFIX = ".md"

_HEADER = re.compile(r"\A\s*<!--(.*?)-->", re.DOTALL)
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True, slots=True)
class Prompt:
    """One prompt file, parsed.

    Attributes:
        name: the file's stem (``"select_rooms"``); what requests and results record.
        template: the text sent to the model, before rendering (the file without its header,
            stripped of surrounding blank space).
        header: the header comment's text (what the prompt is for, placeholders, reply format).
        sha256: SHA-256 hex digest of the whole file's UTF-8 bytes.
        placeholders: the names of the template's ``{name}`` placeholders.
    """

    name: str
    template: str
    header: str
    sha256: str
    placeholders: frozenset[str]

    def render(self, **values: Any) -> str:
        """The template with every placeholder replaced by ``str(values[name])``.

        Raises:
            ConfigError: a placeholder has no value, or a value names no placeholder.
        """
        missing = sorted(self.placeholders - set(values))
        unknown = sorted(set(values) - self.placeholders)
        if missing or unknown:
            raise ConfigError(
                f"prompt {self.name!r}: missing value(s) {missing}, unknown value(s) {unknown}; "
                f"placeholders: {sorted(self.placeholders)}"
            )
        return self.template.format_map({name: str(value) for name, value in values.items()})


def parse_prompt(name: str, content: str) -> Prompt:
    """A :class:`Prompt` named ``name`` from a prompt file's text ``content``.

    Raises:
        FormatError: the text does not start with a ``<!-- ... -->`` header, its template is
            empty, or a placeholder is not a plain identifier (``{x.y}``, ``{x!r}``, ``{x:>3}``,
            ``{0}``, ``{}``) or a brace is unmatched.
    """
    match = _HEADER.match(content)
    if match is None:
        raise FormatError(f"prompt {name!r}: must start with a header comment <!-- ... -->")
    template = content[match.end() :].strip()
    if not template:
        raise FormatError(f"prompt {name!r}: has no text after its header")
    placeholders = set()
    try:
        fields = list(string.Formatter().parse(template))
    except ValueError as exc:
        raise FormatError(f"prompt {name!r}: {exc} (write literal braces as {{{{ and }}}})") from exc
    for _, field_name, format_spec, conversion in fields:
        if field_name is None:
            continue
        if not _IDENTIFIER.match(field_name) or format_spec or conversion:
            spec = field_name + (f"!{conversion}" if conversion else "") + (f":{format_spec}" if format_spec else "")
            raise FormatError(
                f"prompt {name!r}: placeholder {{{spec}}} is not a plain {{name}} "
                "(write literal braces as {{ and }})"
            )
        placeholders.add(field_name)
    return Prompt(
        name=name,
        template=template,
        header=match.group(1).strip(),
        sha256=hashlib.sha256(content.encode("utf-8")).hexdigest(),
        placeholders=frozenset(placeholders),
    )


def _folder(prompts_dir: str | Path | None) -> Any:
    """The package's prompt folder (a Traversable), or ``prompts_dir`` as a Path."""
    if prompts_dir is None:
        return resources.files("obsgraph.reasoning").joinpath("prompts")
    folder = Path(prompts_dir).expanduser()
    if not folder.is_dir():
        raise ConfigError(f"prompts_dir {str(folder)!r} is not a folder")
    return folder


def list_prompts(prompts_dir: str | Path | None = None) -> tuple[str, ...]:
    """The names of the prompt files in ``prompts_dir`` (default: the package's), sorted."""
    folder = _folder(prompts_dir)
    return tuple(
        sorted(entry.name[: -len(PROMPT_SUFFIX)] for entry in folder.iterdir() if entry.name.endswith(PROMPT_SUFFIX))
    )


def load_prompt(name: str, prompts_dir: str | Path | None = None) -> Prompt:
    """Load prompt ``name`` (the file ``<name>.md``) from ``prompts_dir`` (default: the package's).

    Raises:
        ConfigError: ``name`` is not a lower-case file stem, or there is no such prompt.
        FormatError: the file is malformed (see :func:`parse_prompt`).
    """
    if not _NAME.match(name):
        raise ConfigError(f"prompt name {name!r} must be lower case letters, digits and underscores")
    entry = _folder(prompts_dir).joinpath(name + PROMPT_SUFFIX)
    if not entry.is_file():
        raise ConfigError(f"no prompt {name!r}; known: {list(list_prompts(prompts_dir))}")
    return parse_prompt(name, entry.read_text(encoding="utf-8"))
