"""``--config FILE.toml`` (values replace the defaults, flags override the file, bad keys and
values are usage errors naming the key and the file) and errors that name flags, not fields."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from obsgraph.cli.main import build_parser, main
from obsgraph.cli.options import flag_message, naming_flags, parse_command_line
from obsgraph.core import Intrinsics, Observation, Pose
from obsgraph.core.errors import ConfigError
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.recorded import EpisodeWriter

#: Every command with settings, and so with --config.
WITH_SETTINGS = [
    "sim house",
    "sim render",
    "sim record",
    "build",
    "ask",
    "demo",
    "bench em-eqa",
    "bench a-eqa",
    "bench goat",
    "bench graph",
]


def _settings(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "settings.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _parsed(argv: list[str]) -> argparse.Namespace:
    return parse_command_line(build_parser, argv)[1]


@pytest.mark.parametrize("command", WITH_SETTINGS)
def test_every_command_with_settings_takes_a_config_file(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main([*command.split(), "--help"])
    assert "--config FILE.toml" in capsys.readouterr().out


def test_the_files_values_replace_the_defaults_and_flags_override_the_file(tmp_path: Path, capsys) -> None:
    out = tmp_path / "house.json"
    settings = _settings(tmp_path, f'seed = 4\nrooms = 3\nout = "{out}"\n')
    assert main(["sim", "house", "--config", str(settings)]) == 0  # --out, required, comes from the file
    house = House.load(out)
    assert house.seed == 4 and len(house.rooms) == 3 and "house 4: 3 rooms" in capsys.readouterr().out
    assert main(["sim", "house", "--config", str(settings), "--seed", "5", "--out", str(tmp_path / "h5.json")]) == 0
    house = House.load(tmp_path / "h5.json")
    assert house.seed == 5 and len(house.rooms) == 3  # the flag wins; the file's other values stay
    assert not (tmp_path / "house.json").read_text() == (tmp_path / "h5.json").read_text()


def test_values_are_converted_as_the_options_convert_them(tmp_path: Path) -> None:
    settings = _settings(
        tmp_path,
        'houses = 2\nobject-density = 1\nno-progress = true\nrenderer = "numpy"\n'
        'llm-deadline = 30\nout = "run"\nscene = ["00800-TEEsavR23oF"]\nray = true\n',
    )
    args = _parsed(["bench", "a-eqa", "--config", str(settings)])
    assert args.houses == 2 and args.object_density == 1.0 and isinstance(args.object_density, float)
    assert args.no_progress is True and args.renderer == "numpy" and args.llm_deadline == 30.0
    assert args.out == Path("run") and args.scene == ["00800-TEEsavR23oF"] and args.ray == "local"
    assert args.seed == 3000  # not in the file: the default
    args = _parsed(["bench", "a-eqa", "--config", str(settings), "--houses", "7", "--scene", "x"])
    assert args.houses == 7 and args.scene == ["00800-TEEsavR23oF", "x"]  # argparse appends to the default


def test_the_help_shows_the_files_values_as_defaults(tmp_path: Path, capsys) -> None:
    settings = _settings(tmp_path, "houses = 7\n")
    with pytest.raises(SystemExit) as exited:
        main(["bench", "em-eqa", "--config", str(settings), "--help"])
    assert exited.value.code == 0
    assert "number of generated houses (default 7)" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("telepathy = 1\n", ["unknown key 'telepathy'", "obsgraph bench em-eqa has no option --telepathy"]),
        ("questions_per_house = 2\n", ["unknown key 'questions_per_house'", "did you mean 'questions-per-house'"]),
        ('houses = "two"\n', ["houses = 'two': expected an integer"]),
        ("houses = 2.5\n", ["houses = 2.5: expected an integer"]),
        ("houses = true\n", ["houses = True: expected an integer"]),
        ('renderer = "opengl"\n', ["renderer = 'opengl': not one of 'auto', 'mujoco', 'numpy'"]),
        ('no-progress = "yes"\n', ["no-progress = 'yes': expected true or false"]),
        ("llm-deadline = -1\n", ["llm-deadline = -1: must be a positive"]),
        ("[houses]\nn = 1\n", ["expected an integer"]),
        ("houses = \n", ["is not valid TOML"]),
    ],
)
def test_a_bad_key_or_value_is_a_usage_error_naming_the_key_and_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, words: list[str]
) -> None:
    settings = _settings(tmp_path, text)
    assert main(["bench", "em-eqa", "--config", str(settings), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("obsgraph: error: ") and err.count("\n") == 1 and str(settings) in err
    assert all(w in err for w in words), err
    assert not (tmp_path / "run").exists()


def test_a_missing_file_is_a_usage_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--config", str(tmp_path / "none.toml")]) == 2
    assert f"cannot read --config {tmp_path / 'none.toml'}" in capsys.readouterr().err


def test_without_the_file_a_required_option_is_still_required(tmp_path: Path, capsys) -> None:
    settings = _settings(tmp_path, "seed = 4\n")
    with pytest.raises(SystemExit) as exited:
        main(["sim", "house", "--config", str(settings)])
    assert exited.value.code == 2 and "--out" in capsys.readouterr().err


def test_a_demo_settings_file_runs_and_the_demo_records_its_settings(tmp_path: Path, capsys) -> None:
    out = tmp_path / "demo"
    settings = _settings(
        tmp_path,
        f'rooms = 4\nmax-steps = 3\nrenderer = "numpy"\ntext-embedder = "words"\n'
        f'width = 64\nheight = 48\nout = "{out}"\n',
    )
    assert main(["demo", "--config", str(settings), "--max-steps", "2"]) == 0
    document = json.loads((out / "demo.json").read_text())
    assert document["format"] == "obsgraph-demo"
    assert document["settings"] == {
        "seed": 0,
        "n_rooms": 4,
        "question_index": None,
        "max_steps": 2,
        "method": "obsgraph",
        "width": 64,
        "height": 48,
        "renderer": "numpy",
        "text_embedder": "words",
    }
    assert document["house_rooms"] == 4 and document["question"]["text"] in capsys.readouterr().out


def test_the_demo_and_sim_say_which_house_a_seed_is(capsys) -> None:
    """``demo --seed 0`` has 5 rooms and ``sim --seed 0`` 9: the demo fixes the room count. Both
    help texts say so, and the demo's house is sim's with --rooms 5."""
    assert len(generate_house(0, HouseConfig()).rooms) != 5
    for command in (["demo"], ["sim", "house"]):
        with pytest.raises(SystemExit):
            main([*command, "--help"])
        assert "demo --seed S is the house of sim --seed S --rooms 5" in " ".join(capsys.readouterr().out.split())


# ------------------------------------------------------------------------------ flag names


def test_flag_message_replaces_whole_field_names_only() -> None:
    fields = {"n_rooms": "--rooms", "seed": "--seed", " or None": ""}
    assert (
        flag_message("HouseConfig.n_rooms must be an integer in [1, 40] or None, got 0", fields)
        == "--rooms must be an integer in [1, 40], got 0"
    )
    assert (
        flag_message("n_rooms_range and question_seed and --seed", fields)
        == "n_rooms_range and question_seed and --seed"
    )


def test_naming_flags_leaves_other_errors_alone() -> None:
    with pytest.raises(ConfigError, match="^HouseConfig: --rooms must be in"), naming_flags({}):
        raise ConfigError("HouseConfig: --rooms must be in [1, 40]")
    with pytest.raises(ConfigError, match="^--rooms must be"), naming_flags({"n_rooms": "--rooms"}):
        raise ConfigError("HouseConfig: n_rooms must be")
    with pytest.raises(KeyError), naming_flags({"n_rooms": "--rooms"}):
        raise KeyError("n_rooms")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["demo", "--max-steps", "-1"], "--max-steps must be an integer >= 0, got -1"),
        (["demo", "--rooms", "0"], "--rooms must be an integer in [1, 40], got 0"),
        (["sim", "render", "--hfov-deg", "5", "--out", "R"], "--hfov-deg must be a number in [10, 170], got 5.0"),
        (["sim", "render", "--width", "100000", "--out", "R"], "--width must be an integer in [8, 4096], got 100000"),
        (["bench", "em-eqa", "--houses", "0", "--out", "R"], "--houses must be an integer >= 1, got 0"),
        (
            ["bench", "em-eqa", "--look-around-views", "-1", "--out", "R"],
            "--look-around-views must be an integer >= 0, got -1",
        ),
        (["bench", "em-eqa", "--workers", "0", "--out", "R"], "--workers must be an integer >= 1, got 0"),
        (["bench", "goat", "--subtasks", "0", "--out", "R"], "--subtasks must be an integer >= 1, got 0"),
        (["bench", "graph", "--room-iou", "2", "--out", "R"], "--room-iou must be a number in (0, 1], got 2.0"),
        (["build", "EPISODE", "--steps-of", "0", "--out", "R"], "--steps-of must be an integer >= 1, got 0"),
    ],
)
def test_a_bad_flag_value_names_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch, argv: list[str], message: str
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("obsgraph: error: ") and message in err, err
    assert "Config" not in err and "_" not in err.split("got")[0]


def test_an_openai_reasoner_without_a_key_names_the_flag(tmp_path: Path, capsys, monkeypatch) -> None:
    pytest.importorskip("openai")
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    assert main(["bench", "a-eqa", "--reasoner", "openai", "--houses", "1", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "set the environment variable OPENAI_API_KEY or, for another server, pass --base-url URL" in err
    assert "api_key=" not in err and "OpenAIConfig" not in err
    assert main(["bench", "a-eqa", "--reasoner", "openai", "--model", "", "--out", str(tmp_path / "run")]) == 2
    assert "--model must be a non-empty string, got ''" in capsys.readouterr().err


def test_the_learned_detector_without_weights_names_the_flag(tmp_path: Path, capsys) -> None:
    k = Intrinsics.from_hfov(16, 12, 90.0)
    with EpisodeWriter(tmp_path / "episode", k) as writer:
        writer.add(
            Observation(
                np.zeros((12, 16, 3), np.uint8),
                np.full((12, 16), 2.0, np.float32),
                Pose.from_translation([0.0, 0.0, 1.2]),
                k,
                frame_index=0,
            )
        )
    args = ["build", str(tmp_path / "episode"), "--out", str(tmp_path / "g"), "--detector", "yolo-world"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("obsgraph: error: --detector-weights is not set: download YOLO-World weights")
    assert main([*args, "--detector-weights", str(tmp_path / "none.pt")]) == 2
    err = capsys.readouterr().err
    assert f"--detector-weights: no weights file at {tmp_path / 'none.pt'}" in err and "weights_path" not in err


def test_sim_record_names_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = [
        "sim",
        "record",
        "--seed",
        "2",
        "--rooms",
        "1",
        "--width",
        "32",
        "--height",
        "24",
        "--renderer",
        "numpy",
        "--out",
        str(tmp_path / "tour"),
    ]
    assert main(args) == 0
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "already holds an episode" in err and "pass --overwrite to replace it" in err and "=True" not in err


def test_a_7scenes_sequence_without_gravity_says_what_to_do_not_which_argument(tmp_path: Path, capsys) -> None:
    from PIL import Image

    np.savetxt(tmp_path / "frame-000000.pose.txt", np.eye(4))
    Image.fromarray(np.zeros((12, 16, 3), np.uint8)).save(tmp_path / "frame-000000.color.png")
    Image.fromarray(np.full((12, 16), 1000, np.uint16)).save(tmp_path / "frame-000000.depth.png")
    assert main(["build", str(tmp_path), "--out", str(tmp_path / "graph")]) == 1
    err = capsys.readouterr().err
    assert "no gravity-direction.txt" in err and "write the source world's gravity direction" in err
    assert "gravity_world" not in err and "align_gravity" not in err
