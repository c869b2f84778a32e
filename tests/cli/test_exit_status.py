"""The CLI's exit statuses: 2 for a usage error (argparse, a ConfigError, no command), 1 for a run
failure (any other library error, an operating-system error), 130 when interrupted."""

from __future__ import annotations

import argparse
import sys
import types
from pathlib import Path

import pytest

import obsgraph.cli.main as cli_main
from obsgraph.cli.main import main
from obsgraph.core.errors import (
    BackendUnavailable,
    ConfigError,
    FormatError,
    LLMReplyError,
    LLMUnavailable,
    NodeNotFound,
    TargetUnreachable,
)


def _only_command_raising(monkeypatch: pytest.MonkeyPatch, error: BaseException) -> None:
    """Make ``obsgraph fail`` the CLI's one command, and let it raise ``error``."""

    def fail(_args: argparse.Namespace) -> int:
        raise error

    def register(subparsers: argparse._SubParsersAction) -> None:
        subparsers.add_parser("fail").set_defaults(handler=fail)

    monkeypatch.setitem(sys.modules, "fake_failing_command", types.SimpleNamespace(register=register))
    monkeypatch.setattr(cli_main, "COMMAND_MODULES", ("fake_failing_command",))


@pytest.mark.parametrize(
    ("error", "status"),
    [
        (ConfigError("--width must be positive"), 2),
        (FormatError("graph.json: truncated"), 1),
        (NodeNotFound("O7"), 1),
        (TargetUnreachable("no path to (3, 4)"), 1),
        (LLMUnavailable("server kept failing"), 1),
        (LLMReplyError("no valid reply"), 1),
        (BackendUnavailable("open_clip", "perception"), 1),
        (FileNotFoundError(2, "No such file or directory", "/gone"), 1),
        (KeyboardInterrupt(), 130),
    ],
    ids=lambda value: type(value).__name__ if isinstance(value, BaseException) else str(value),
)
def test_each_error_kind_has_its_status_and_a_one_line_message(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], error: BaseException, status: int
) -> None:
    _only_command_raising(monkeypatch, error)
    assert main(["fail"]) == status
    err = capsys.readouterr().err
    assert err.startswith("obsgraph: ") and err.count("\n") == 1 and "Traceback" not in err


def test_a_config_error_from_a_real_command_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim", "render", "--seed", "0", "--rooms", "99", "--out", str(tmp_path / "x")]) == 2
    assert (
        capsys.readouterr().err == "obsgraph: error: --rooms must be an integer in [1, 40], got 99\n"
    )  # the flag, not the field


def test_a_format_error_from_a_real_command_is_a_run_failure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "graph.json").write_text('{"format": "obsgraph-gr')  # a saved graph cut short
    assert main(["show", str(tmp_path)]) == 1
    assert "obsgraph: error:" in capsys.readouterr().err


def test_an_os_error_from_a_real_command_is_a_run_failure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert main(["sim", "house", "--seed", "4", "--out", str(blocker / "house.json")]) == 1
    assert "not a folder" in capsys.readouterr().err


def test_no_command_prints_the_help_and_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "usage: obsgraph" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exited:  # a command group without its sub-command: argparse's refusal
        main(["bench"])
    assert exited.value.code == 2


def test_a_command_line_argparse_refuses_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exited:
        main(["sim", "house", "--seed", "four", "--out", "house.json"])
    assert exited.value.code == 2 and "invalid int value" in capsys.readouterr().err
