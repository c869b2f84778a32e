"""Every option of every command says what it does and, when it has one, its default; the help
pages read as plain text."""

from __future__ import annotations

import argparse
from collections.abc import Iterator

import pytest

from obsgraph.cli.main import build_parser, main


def _commands(parser: argparse.ArgumentParser, path: str = "obsgraph") -> Iterator[tuple[str, argparse.ArgumentParser]]:
    """``(command path, parser)`` of the parser and every sub-command under it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _commands(sub, f"{path} {name}")


def _options() -> Iterator[tuple[str, argparse.ArgumentParser, argparse.Action]]:
    for path, parser in _commands(build_parser()):
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)):
                continue
            yield path, parser, action


def _spellings(default: object) -> set[str]:
    """How a default may be written in a help text: as str() prints it, floats also as ``%g``."""
    spellings = {str(default)}
    if isinstance(default, float):
        spellings.add(f"{default:g}")
    return spellings


OPTIONS = list(_options())


def test_the_walk_finds_every_command() -> None:
    paths = {path for path, _, _ in OPTIONS}
    assert {
        "obsgraph sim house",
        "obsgraph sim render",
        "obsgraph sim record",
        "obsgraph build",
        "obsgraph show",
        "obsgraph ask",
        "obsgraph demo",
        "obsgraph bench em-eqa",
        "obsgraph bench a-eqa",
        "obsgraph bench goat",
        "obsgraph bench graph",
    } <= paths


@pytest.mark.parametrize(
    ("path", "parser", "action"),
    OPTIONS,
    ids=[f"{path}:{(action.option_strings or [action.dest])[-1]}" for path, _, action in OPTIONS],
)
def test_each_option_has_a_help_that_states_its_default(
    path: str, parser: argparse.ArgumentParser, action: argparse.Action
) -> None:
    text = parser._get_formatter()._expand_help(action) if action.help else ""
    assert text.strip() and action.help is not argparse.SUPPRESS, f"{path} {action.option_strings}: no help"
    default = action.default
    if default is None or default is False:
        return
    assert "default" in text, f"{path} {action.option_strings}: the help does not state the default: {text!r}"
    assert any(s in text for s in _spellings(default)), (
        f"{path} {action.option_strings}: the help does not state the default {default!r}: {text!r}"
    )


def test_each_command_has_a_one_line_help() -> None:
    for path, parser in _commands(build_parser()):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for choice in action._choices_actions:
                    assert choice.help, f"{path} {choice.dest}: no help"


def test_the_top_level_help_reads_as_plain_text(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exited:
        main(["--help"])
    assert exited.value.code == 0
    text = capsys.readouterr().out
    assert "``" not in text and ":class:" not in text and ":func:" not in text
    assert "usage: obsgraph" in text and "demo" in text and "bench" in text


@pytest.mark.parametrize("path", [path for path, _ in _commands(build_parser())])
def test_no_help_page_has_doc_markup(path: str, capsys: pytest.CaptureFixture[str]) -> None:
    argv = path.split()[1:]
    with pytest.raises(SystemExit):
        main([*argv, "--help"])
    text = capsys.readouterr().out
    assert "``" not in text and ":class:" not in text and ":data:" not in text and "%(" not in text


def test_starting_the_cli_imports_no_heavy_module() -> None:
    """``obsgraph --help`` and the commands that need no model start without torch, the MiniLM
    packages, MuJoCo, matplotlib, jinja2 (pages import it when they are written) or scipy.stats
    (the bootstrap imports it); about half a second of ``scipy.stats`` used to be paid by every
    command."""
    import subprocess
    import sys

    heavy = [
        "torch",
        "sentence_transformers",
        "transformers",
        "mujoco",
        "matplotlib",
        "jinja2",
        "scipy.stats",
        "open_clip",
        "ultralytics",
        "openai",
        "ray",
    ]
    code = (
        "import sys; from obsgraph.cli.main import build_parser; build_parser(); "
        f"print([m for m in {heavy!r} if m in sys.modules])"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]", result.stdout
