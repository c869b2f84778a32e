"""``obsgraph sim``: house JSON, rendered pictures, recorded tours, and errors without tracebacks."""

from __future__ import annotations

from pathlib import Path

from PIL import Image

from obsgraph.cli.main import main
from obsgraph.envs.embedded.house import House
from obsgraph.envs.recorded import open_episode


def test_sim_house_writes_loadable_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "house.json"
    assert main(["sim", "house", "--seed", "4", "--out", str(out)]) == 0
    house = House.load(out)
    assert house.seed == 4 and "rooms" in capsys.readouterr().out


def test_sim_render_writes_pictures(tmp_path: Path) -> None:
    out = tmp_path / "render"
    args = ["sim", "render", "--seed", "1", "--views", "2", "--width", "80", "--height", "60", "--out", str(out)]
    assert main(args + ["--renderer", "numpy"]) == 0
    rgb = sorted(out.glob("*-rgb.png"))
    assert len(rgb) == 2 and len(list(out.glob("*-depth.png"))) == 2 and len(list(out.glob("*-ids.png"))) == 2
    assert Image.open(rgb[0]).size == (80, 60)
    assert (out / "top_down.png").exists()


def test_sim_record_writes_an_episode(tmp_path: Path, capsys) -> None:
    out = tmp_path / "tour"
    args = ["sim", "record", "--seed", "2", "--rooms", "4", "--width", "48", "--height", "36", "--renderer", "numpy"]
    assert main(args + ["--out", str(out)]) == 0
    assert len(open_episode(out)) > 10
    assert main(args + ["--out", str(out)]) == 1  # refuses to overwrite, with a message, no traceback
    err = capsys.readouterr().err
    assert "already holds an episode" in err and "Traceback" not in err


def test_bad_input_is_a_message(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["sim", "render", "--seed", "0", "--rooms", "99", "--out", str(tmp_path / "x")]) == 2
    assert "error" in capsys.readouterr().err


def test_an_os_error_is_a_message_and_exit_status_1(tmp_path: Path, capsys) -> None:
    """A path the system cannot write (here: under a file, which even root cannot) used to end in a
    Python traceback."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert main(["sim", "house", "--seed", "4", "--out", str(blocker / "house.json")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("obsgraph: error:") and "a-file" in err and "Traceback" not in err


def test_sizes_that_cannot_work_are_refused_before_any_work(tmp_path: Path, capsys) -> None:
    """``sim render --width 100000`` ran out of memory; ``build --voxel-size-m 1e-9`` ended in
    numpy's "invalid dims"."""
    assert main(["sim", "render", "--seed", "0", "--width", "100000", "--out", str(tmp_path / "r")]) == 2
    assert "4096" in capsys.readouterr().err and not (tmp_path / "r").exists()
    import pytest

    from obsgraph.core.errors import ConfigError
    from obsgraph.graph.objects import ObjectLayerConfig

    with pytest.raises(ConfigError, match="voxel_size_m"):
        ObjectLayerConfig(voxel_size_m=1e-9)


def test_a_huge_render_is_a_usage_error_not_out_of_memory(tmp_path: Path, capsys) -> None:
    """``sim render --width 100000`` ran the machine out of memory instead of failing."""
    assert main(["sim", "render", "--seed", "0", "--width", "100000", "--out", str(tmp_path / "r")]) == 2
    assert (
        "--width must be an integer in [8, 4096], got 100000" in capsys.readouterr().err
        and not (tmp_path / "r").exists()
    )
