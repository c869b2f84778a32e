"""What the commands' options share: ``--config FILE.toml``, errors that name flags, and the
options that choose backends.

**Settings files.** A command that has settings takes ``--config FILE.toml`` (:func:`add_config_option`):
a TOML file whose keys are the command's long option names without the leading dashes
(``questions-per-house = 2`` for ``--questions-per-house 2``; a flag such as ``--no-progress`` is
``no-progress = true``, a repeatable option such as ``--scene`` takes a list, to which the
command line's ``--scene`` adds). The file's values replace the defaults and a flag given on the
command line overrides the file; a path in the file is read as on the command line (relative to
the current folder). Positional arguments (``EPISODE_DIR``) are not settings.
:func:`parse_command_line` reads the file with :mod:`tomllib`, checks each key against the
command's options and each value against the option's type and choices, then parses the command
line again on top of those defaults. An unknown key, a value of the wrong type, an unreadable file
or one that is not TOML is a :class:`~obsgraph.core.errors.ConfigError` naming the key and the file
(exit status 2).

**Errors that name flags.** The library's configs name their class and Python field in their
errors (``HouseConfig.n_rooms must be an integer in [1, 40] or None, got 99``;
:mod:`obsgraph.core.checks`), as a library caller needs. A command builds those configs from its
flags inside :func:`naming_flags`, which rewrites such an error's message at the CLI's boundary
so that it names the flag instead (``--rooms must be an integer in [1, 40], got 99``); the
library's own errors are unchanged.

**Backend options.** The reasoner's options (:func:`add_reasoner_options`, read back by
:func:`reasoner_settings` for :func:`~obsgraph.bench.reasoners.make_reasoner_factory`; flags
:data:`REASONER_FLAGS`) are shared by ``ask`` and the benchmarks, the detector's
(:func:`add_detector_options`, :func:`detector_settings`; flags with the other build settings'
in :data:`BUILD_FLAGS`) by ``build`` and ``bench em-eqa``.
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from obsgraph.bench.graph_build import LEARNED_DETECTOR_SETTINGS, BuildConfig
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.registry import DETECTORS, REASONERS
from obsgraph.reasoning.openai_client import OpenAIConfig

__all__ = [
    "BUILD_FLAGS",
    "CONFIG_OPTION",
    "REASONER_FLAGS",
    "add_config_option",
    "add_detector_options",
    "add_reasoner_options",
    "detector_settings",
    "flag_message",
    "load_config_file",
    "naming_flags",
    "parse_command_line",
    "reasoner_settings",
]

#: The settings-file option every command with settings takes.
CONFIG_OPTION = "--config"

#: ``dest`` of the ``--config`` option in a parsed namespace.
_CONFIG_DEST = "config_file"


def add_config_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--config FILE.toml`` to a command's parser (module docstring); called after the
    command's other options, so that the help's example is one of them."""
    parser.add_argument(
        CONFIG_OPTION,
        dest=_CONFIG_DEST,
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="read settings from a TOML file whose keys are this command's long option names "
        f"without the dashes ({_example(parser)}); flags given on the command line override "
        "the file",
    )


def _example(parser: argparse.ArgumentParser) -> str:
    """A line or two of a settings file for ``parser``, for its help: an option with a number and
    a flag, as far as it has them."""
    actions = _settable(parser)
    lines = []
    numbers = [(k, a) for k, a in actions.items() if a.type in (int, float) and a.default is not None]
    number = next((n for n in numbers if n[0] in ("houses", "seed")), numbers[0] if numbers else None)
    if number is not None:
        lines.append(f"{number[0]} = {number[1].default}")
    else:
        text = next(((k, a) for k, a in actions.items() if isinstance(a.default, str)), None)
        if text is not None:
            lines.append(f'{text[0]} = "{text[1].default}"')
    flag = next((k for k, a in actions.items() if isinstance(a, argparse._StoreTrueAction)), None)
    if flag is not None:
        lines.append(f"{flag} = true")
    return "e.g. " + ", ".join(lines) if lines else 'e.g. out = "DIR"'


# ------------------------------------------------------------------------------ settings files


def _settable(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """``{key: action}`` of the options a settings file may set: every long option but
    ``--help`` and ``--config``, keyed by its name without the dashes."""
    keys: dict[str, argparse.Action] = {}
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)):
            continue
        if action.dest == _CONFIG_DEST:
            continue
        for option in action.option_strings:
            if option.startswith("--"):
                keys[option[2:]] = action
    return keys


def _kind(action: argparse.Action) -> str:
    """What a settings file must give for ``action``, for messages."""
    if action.type is int:
        return "an integer"
    if action.type is float:
        return "a number"
    if action.nargs == 0:
        return "true or false"
    return "a string"


def _scalar(action: argparse.Action, key: str, value: Any, where: str) -> Any:
    """One value of ``key`` converted as the option converts its text, or a ConfigError."""
    wrong = ConfigError(f"{where}: {key} = {value!r}: expected {_kind(action)} (as --{key} takes)")
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise wrong
    kind = action.type
    if kind is int:
        if not isinstance(value, int):
            raise wrong
        converted: Any = value
    elif kind is float:
        converted = float(value)
    elif kind is None or kind is str or kind is Path:
        if not isinstance(value, str):
            raise wrong
        converted = value if kind is None else kind(value)
    elif callable(kind):
        try:
            converted = kind(str(value))
        except (argparse.ArgumentTypeError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: {key} = {value!r}: {exc}") from exc
    else:  # pragma: no cover - argparse types are callables
        raise wrong
    if action.choices is not None and converted not in action.choices:
        choices = ", ".join(repr(c) for c in action.choices)
        raise ConfigError(f"{where}: {key} = {value!r}: not one of {choices}")
    return converted


def _value(action: argparse.Action, key: str, value: Any, where: str) -> Any:
    """The namespace value ``key = value`` in a settings file gives ``action``."""
    if action.nargs == 0:  # store_true / store_false / store_const
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: {key} = {value!r}: expected true or false (--{key} takes no value)")
        if isinstance(action, argparse._StoreFalseAction):
            return not value
        return action.const if value else action.default
    if isinstance(action, argparse._AppendAction):
        if not isinstance(value, list):
            raise ConfigError(f"{where}: {key} = {value!r}: expected a list (--{key} may be given several times)")
        return [_scalar(action, key, v, where) for v in value]
    if action.nargs == "?" and isinstance(value, bool):  # an option with an optional value (--ray [ADDRESS])
        return action.const if value else None
    return _scalar(action, key, value, where)


def load_config_file(path: Path, parser: argparse.ArgumentParser, command: str) -> dict[str, Any]:
    """The ``{dest: value}`` defaults a settings file gives ``parser``'s options (module docstring).

    Args:
        path: the TOML file.
        parser: the command's parser.
        command: the command's name for messages (``"obsgraph bench em-eqa"``).

    Raises:
        ConfigError: the file cannot be read or is not TOML; a key is no option of the command;
            a value has the wrong type or is not one of the option's choices.
    """
    try:
        document = tomllib.loads(Path(path).expanduser().read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot read {CONFIG_OPTION} {path}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{CONFIG_OPTION} {path} is not a UTF-8 text file: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{CONFIG_OPTION} {path} is not valid TOML: {exc}") from exc
    settable = _settable(parser)
    defaults: dict[str, Any] = {}
    for key, value in document.items():
        action = settable.get(key)
        if action is None:
            hint = ""
            close = difflib.get_close_matches(key.replace("_", "-"), list(settable), n=1)
            if close:
                hint = f" (did you mean {close[0]!r}?)"
            raise ConfigError(
                f"{path}: unknown key {key!r}{hint}: {command} has no option --{key}; the keys are its "
                f"long options without the dashes ({command} --help)"
            )
        defaults[action.dest] = _value(action, key, value, str(path))
    return defaults


def _wants_config(argv: Sequence[str]) -> bool:
    return any(token == CONFIG_OPTION or token.startswith(CONFIG_OPTION + "=") for token in argv)


def _command(parser: argparse.ArgumentParser, args: argparse.Namespace) -> tuple[argparse.ArgumentParser, str]:
    """The (sub-)command parser that parsed ``args``, and its name, following each sub-command
    choice recorded in ``args``."""
    name = parser.prog
    while True:
        subparsers = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        chosen = None if subparsers is None else getattr(args, subparsers.dest, None)
        if subparsers is None or chosen is None:
            return parser, name
        parser = subparsers.choices[chosen]
        name = f"{name} {chosen}"


def _without_required(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """``parser`` and its sub-commands with no option required (to find ``--config`` first)."""
    for action in parser._actions:
        action.required = False
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _without_required(sub)
    return parser


def parse_command_line(
    make_parser: Callable[[], argparse.ArgumentParser], argv: Sequence[str] | None
) -> tuple[argparse.ArgumentParser, argparse.Namespace]:
    """Parse ``argv`` with the parser ``make_parser`` builds, with a ``--config`` file's values
    as the command's defaults (module docstring); returns the parser and the namespace.

    A command line with ``--config`` is parsed twice: first without required options (an
    ``--out`` the file gives), to find the command and the file, then on top of the file's
    values. argparse's own refusals exit with status 2 (:class:`SystemExit`), as it does.

    Raises:
        ConfigError: the settings file cannot be used (:func:`load_config_file`).
    """
    tokens = list(sys.argv[1:] if argv is None else argv)
    parser = make_parser()
    if _wants_config(tokens):  # the help, if asked for, comes from the second parse, with the file's defaults
        first = _without_required(make_parser()).parse_args([t for t in tokens if t not in ("-h", "--help")])
    else:
        first = parser.parse_args(tokens)
        if getattr(first, _CONFIG_DEST, None) is None:
            return parser, first
    path = getattr(first, _CONFIG_DEST, None)
    if path is None:
        return parser, parser.parse_args(tokens)
    command, name = _command(parser, first)
    defaults = load_config_file(path, command, name)
    for action in command._actions:
        if action.dest in defaults:
            action.required = False
    command.set_defaults(**defaults)
    return parser, parser.parse_args(tokens)


# ------------------------------------------------------------------------------ flag names


def flag_message(message: str, fields: Mapping[str, str]) -> str:
    """``message`` with each config field of ``fields`` replaced by its flag (``{"n_rooms":
    "--rooms"}``), also where the field is written ``SomeConfig.field``. A field is matched as a
    whole name (``rooms`` is not a field of ``n_rooms_range``); a key may also be a phrase, such
    as ``" or None"`` mapped to ``""`` (a flag left out is None).

    >>> flag_message("HouseConfig.n_rooms must be an integer in [1, 40] or None, got 99",
    ...              {"n_rooms": "--rooms", " or None": ""})
    '--rooms must be an integer in [1, 40], got 99'
    """
    if not fields:
        return message
    keys = sorted(fields, key=len, reverse=True)
    alternatives = []
    for i, key in enumerate(keys):
        before = r"(?<![\w.-])(?:[A-Z]\w*\.)?" if re.match(r"\w", key) else ""
        after = r"(?![\w-])" if re.search(r"\w$", key) else ""
        alternatives.append(f"{before}(?P<k{i}>{re.escape(key)}){after}")
    pattern = re.compile("|".join(alternatives))
    return pattern.sub(lambda match: fields[keys[int(str(match.lastgroup)[1:])]], message)


@contextmanager
def naming_flags(fields: Mapping[str, str]) -> Iterator[None]:
    """Build configs from flags inside this block: a :class:`ConfigError` (or a
    :class:`FormatError`, such as a writer's refusal to replace what is there) raised in it is
    raised again, of the same class, with :func:`flag_message`'s message, naming the flags of
    ``fields`` (field -> flag)."""
    try:
        yield
    except (ConfigError, FormatError) as exc:
        renamed = flag_message(str(exc), fields)
        if renamed != str(exc):  # a config's class, where config_from_dict names it, means nothing on a command line
            renamed = re.sub(r"^[A-Z]\w*Config: ", "", renamed)
        if renamed == str(exc):
            raise
        raise (ConfigError if isinstance(exc, ConfigError) else FormatError)(renamed) from exc


# ------------------------------------------------------------------------------ backend options

#: The flags of the build settings (:class:`~obsgraph.bench.graph_build.BuildConfig`), by the
#: config field (or phrase of a backend's message) each sets, for errors (:func:`naming_flags`).
BUILD_FLAGS: dict[str, str] = {
    LEARNED_DETECTOR_SETTINGS: "--detector yolo-world --detector-weights yolov8s-worldv2.pt [--sam-weights sam2.1_b.pt] "
    "[--detector-classes FILE]",
    "the learned detector (yolo-world)": "the learned detector (--detector yolo-world)",
    "detector_weights": "--detector-weights",
    "detector_classes": "--detector-classes",
    "sam_weights": "--sam-weights",
    "embedder_weights": "--embedder-weights",
    "room_classifier": "--room-classifier",
    "weights_path": "--detector-weights",
    "sam_weights_path": "--sam-weights",
    "YoloWorldDetectorConfig.classes": "--detector-classes",
    "OpenClipEmbedder": "--embedder clip",
    "pretrained=": "--embedder-weights ",
    " (with model_name='ViT-B-32')": "",
    "voxel_size_m": "--voxel-size-m",
    "steps_of": "--steps-of",
    "floor_z_m": "--floor-z-m",
    "stride": "--stride",
    "max_frames": "--max-frames",
    " or None": "",
    # a 7-Scenes sequence without its gravity file: build has no flag for the reader's settings
    "pass gravity_world=(gx, gy, gz) or align_gravity=False to keep the source world": "write the source world's gravity direction (three numbers) to gravity-direction.txt there",
}

#: The reasoner's flags, by the setting each gives (``obsgraph ask`` and the benchmarks).
REASONER_FLAGS: dict[str, str] = {
    "OpenAIConfig.model": "--model",
    "OpenAIConfig.base_url": "--base-url",
    "OpenAIConfig.deadline_s": "--llm-deadline",
    "or pass api_key=...; for another server set OpenAIConfig.base_url": "or, for another server, pass --base-url URL",
}


def add_detector_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--detector``, ``--detector-weights``, ``--detector-classes`` and ``--sam-weights``
    (read back by :func:`detector_settings`)."""
    default = BuildConfig().detector
    parser.add_argument(
        "--detector", choices=DETECTORS.names(), default=default, help=DETECTORS.describe(default=default)
    )
    parser.add_argument(
        "--detector-weights",
        default=None,
        metavar="FILE",
        help="yolo-world: local ultralytics YOLO-World weights (yolov8s-worldv2.pt)",
    )
    parser.add_argument(
        "--detector-classes",
        default=None,
        metavar="FILE",
        help="yolo-world: vocabulary, one class per line (default: the embedded catalog's categories)",
    )
    parser.add_argument(
        "--sam-weights",
        default=None,
        metavar="FILE",
        help="yolo-world: local SAM weights for masks (default: depth-band box masks)",
    )


def detector_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`~obsgraph.bench.graph_build.BuildConfig` fields of :func:`add_detector_options`' options."""
    return {
        "detector": args.detector,
        "detector_weights": args.detector_weights,
        "detector_classes": args.detector_classes,
        "sam_weights": args.sam_weights,
    }


def add_reasoner_options(parser: argparse.ArgumentParser) -> None:
    """The ``--reasoner``, ``--model``, ``--base-url`` and ``--llm-deadline`` options (shared by
    ``obsgraph ask`` and the benchmarks; read back by :func:`reasoner_settings`)."""
    openai = OpenAIConfig()
    parser.add_argument(
        "--reasoner",
        choices=REASONERS.names(),
        default="offline",
        help="offline (MiniLM + rules, no network) or openai (an OpenAI-compatible server) (default %(default)s)",
    )
    parser.add_argument("--model", default=openai.model, help="model name for --reasoner openai (default %(default)s)")
    parser.add_argument(
        "--base-url",
        default=None,
        metavar="URL",
        help=f"server of --reasoner openai (vLLM, Ollama...) (default OpenAI's); key from {openai.api_key_env}",
    )

    def positive_seconds(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
        if not 0 < value < float("inf"):
            raise argparse.ArgumentTypeError(f"must be a positive, finite number of seconds, got {text!r}")
        return value

    parser.add_argument(
        "--llm-deadline",
        type=positive_seconds,
        default=None,
        metavar="SECONDS",
        help="most seconds one LLM call of --reasoner openai may take, retries and back-off "
        f"included (default {openai.deadline_s:g})",
    )


def reasoner_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The arguments of :func:`~obsgraph.bench.reasoners.make_reasoner_factory` that parsed options
    give: those of :func:`add_reasoner_options` and, where the command has it, ``--text-embedder``
    (else MiniLM)."""
    return {
        "reasoner": args.reasoner,
        "text_embedder": getattr(args, "text_embedder", "minilm"),
        "model": getattr(args, "model", None),
        "base_url": getattr(args, "base_url", None),
        "deadline_s": getattr(args, "llm_deadline", None),
    }
