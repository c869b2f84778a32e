"""Path containment (:func:`obsgraph.core.contained_path`): names from input data stay in their folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from obsgraph.core import FormatError, contained_path


@pytest.fixture
def root(tmp_path: Path) -> Path:
    folder = tmp_path / "sequence"
    (folder / "rgb").mkdir(parents=True)
    (folder / "rgb" / "1.png").write_bytes(b"inside")
    (tmp_path / "outside.png").write_bytes(b"outside")
    return folder


def test_relative_names_inside_the_folder_are_returned_as_given(root: Path) -> None:
    assert contained_path(root, "rgb/1.png", "rgb") == root / "rgb" / "1.png"
    assert contained_path(root, Path("rgb") / "missing.png", "rgb") == root / "rgb" / "missing.png"  # not checked
    assert contained_path(root, "rgb/../rgb/1.png", "rgb") == root / "rgb/../rgb/1.png"  # stays inside
    (root / "link-inside.png").symlink_to(root / "rgb" / "1.png")
    assert contained_path(root, "link-inside.png", "rgb") == root / "link-inside.png"


def test_a_symlinked_root_is_fine(root: Path, tmp_path: Path) -> None:
    (tmp_path / "alias").symlink_to(root)
    assert contained_path(tmp_path / "alias", "rgb/1.png", "rgb") == tmp_path / "alias" / "rgb" / "1.png"


@pytest.mark.parametrize(
    "name", ["../outside.png", "rgb/../../outside.png", "/etc/passwd", "C:\\Windows\\win.ini", "C:x", "", "a\x00b"]
)
def test_names_leaving_the_folder_are_refused(root: Path, name: str) -> None:
    with pytest.raises(FormatError, match="depth.txt: depth entry"):
        contained_path(root, name, "depth.txt: depth")


def test_symlinks_out_of_the_folder_are_refused(root: Path, tmp_path: Path) -> None:
    (root / "rgb" / "2.png").symlink_to(tmp_path / "outside.png")
    (root / "away").symlink_to(tmp_path)
    for name in ("rgb/2.png", "away/outside.png"):
        with pytest.raises(FormatError, match="leaves the folder"):
            contained_path(root, name, "rgb")


def test_the_message_does_not_tell_whether_the_outside_file_exists(root: Path) -> None:
    messages = []
    for name in ("../outside.png", "../no-such-file.png"):
        with pytest.raises(FormatError) as caught:
            contained_path(root, name, "rgb")
        messages.append(str(caught.value).replace(name, "NAME"))
    assert messages[0] == messages[1]
    assert "missing" not in messages[0] and "exist" not in messages[0]


def test_relative_name_is_the_lexical_check_before_the_folder_is_known() -> None:
    from obsgraph.core import relative_name

    for name in ("hm3d-v0/000-hm3d-BFRyYbPCCPE", "a/./b", "..hidden/x", "a//b"):
        assert relative_name(name, "episode_history") == name
    for name in ("../x", "a/../../x", "a\\..\\x", "..", "/etc", "C:/x", "C:x", "\\\\host\\share", "", "a\x00b"):
        with pytest.raises(FormatError, match="episode_history entry"):
            relative_name(name, "episode_history")
