"""Fuzzing the readers of recorded datasets a user hands over: the TUM RGB-D and 7-Scenes readers
and the OpenEQA question loader.

Each target builds a small valid dataset once (8×6 images, three frames; a question file), then for
each of 1,000 generated cases copies it and applies one to three damages: index lines cut short,
garbled or with bad numbers (NaN, inf, overflowing, malformed), poses that are not rigid and
quaternions that are not unit, missing files, names with ``..`` or absolute ones, symbolic links
out of the folder (to decoy files and folders that hold valid data) or in loops, image files cut
short, garbage, of the wrong size, mode or type; for OpenEQA, malformed JSON, wrong types, missing
keys, huge strings and hostile episode-history names. Reading the damaged dataset and every frame
it returns must give a correct result (checked below) or raise a typed
:class:`~obsgraph.core.errors.ObsGraphError`, never another exception, and must never open a file or
list a folder outside the dataset (:mod:`opened_files` states the rule).
"""

from __future__ import annotations

import gzip
import io
import json
import math
import os
import shutil
import struct
import warnings
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers.json_damage import JSON_VALUES, damaged
from helpers.opened_files import paths_outside, recording_opens
from helpers.rigid_cases import NOT_RIGID
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy.spatial.transform import Rotation

from obsgraph.bench.datasets import EQA_CATEGORIES, load_openeqa_questions
from obsgraph.core.errors import ObsGraphError
from obsgraph.core.geometry import check_rigid
from obsgraph.core.paths import contained_path
from obsgraph.envs.recorded import RecordedEpisode, read_7scenes_episode, read_tum_rgbd_episode

FUZZ = settings(
    max_examples=1000,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

W, H = 8, 6
#: ``{sandbox}`` in a name or link target is replaced by the sandbox folder when a damage is applied.
SANDBOX = "{sandbox}"
#: Decoys outside the dataset: valid files and a folder of valid frames a damaged dataset may point at.
DECOYS = (
    f"{SANDBOX}/case/sibling.png",
    f"{SANDBOX}/outside/rgb.png",
    f"{SANDBOX}/outside/depth.png",
    f"{SANDBOX}/outside/list.txt",
    f"{SANDBOX}/outside/pose.txt",
    f"{SANDBOX}/outside/frames",
    f"{SANDBOX}/template",
    "/etc/passwd",
)
#: File names an index file may list instead of its own (the last one leaves the folder and comes back).
HOSTILE_NAMES = (
    "../sibling.png",
    "../../outside/rgb.png",
    f"{SANDBOX}/outside/rgb.png",
    f"{SANDBOX}/case/sibling.png",
    "/etc/passwd",
    "rgb/../../sibling.png",
    "depth/../../outside/depth.png",
    "rgb/../rgb/missing.png",
    "C:\\outside.png",
    "\\\\host\\share\\x.png",
    "C:x.png",
    "rgb",
    ".",
    "..",
    "rgb/",
    "rgb//missing.png",
    "~/x.png",
    "a\x00b.png",
    "rgb/\u00e9.png",
    "file:///etc/passwd",
    "%2e%2e/sibling.png",
    "../rgbd_dataset_freiburg1_xyz/rgb/1305031102.000000.png",
)
#: Numbers a text file may hold instead of its own.
HOSTILE_NUMBERS = (
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "+Infinity",
    "1e309",
    "-1e309",
    "1e-400",
    "0",
    "-0",
    "1e308",
    "-1e308",
    "0x1p3",
    "1_000",
    "1,5",
    "--1",
    "\u0661\u0662",
    "\uff11",
    "",
    "9" * 400,
    "1e",
    ".",
    "e5",
)
NUMBERS = st.sampled_from(HOSTILE_NUMBERS) | st.floats().map(repr)
TOKENS = st.one_of(NUMBERS, st.sampled_from(HOSTILE_NAMES), st.text(max_size=10))
LINES = st.one_of(st.text(max_size=60), st.lists(TOKENS, max_size=9).map(" ".join))
LINE_EDITS = st.one_of(
    st.tuples(st.just("replace"), LINES),
    st.tuples(st.just("insert"), LINES),
    st.tuples(st.just("cut"), st.integers(0, 80)),
    st.tuples(st.just("drop")),
    st.tuples(st.just("duplicate")),
    st.tuples(st.just("field"), st.integers(0, 8), TOKENS),
)
#: ``(mode, format)`` of replacement images: other channel counts, bit depths and file types.
IMAGE_KINDS = (
    ("L", "PNG"),
    ("RGB", "PNG"),
    ("RGBA", "PNG"),
    ("I;16", "PNG"),
    ("1", "PNG"),
    ("P", "PNG"),
    ("LA", "PNG"),
    ("I", "TIFF"),
    ("F", "TIFF"),
    ("I;16B", "TIFF"),
    ("CMYK", "JPEG"),
    ("RGB", "JPEG"),
    ("L", "JPEG"),
    ("RGB", "GIF"),
    ("RGB", "BMP"),
)
IMAGE_SIZES = ((W, H), (H, W), (1, 1), (W + 1, H), (2 * W, 2 * H), (640, 480))
#: Image sizes a PNG header may claim: a decompression bomb, the largest PNG, a wide strip.
HEADER_SIZES = ((20000, 20000), (2**31 - 1, 2**31 - 1), (10**6, 1), (4000, 3000))
FLOATS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324])


def _unit_quaternion(values: Sequence[float]) -> np.ndarray:
    q = np.asarray(values, dtype=np.float64)
    return q / np.linalg.norm(q) if np.linalg.norm(q) > 1e-6 else np.array([0.0, 0.0, 0.0, 1.0])


#: Quaternions ``(x, y, z, w)``: any four numbers, or a rotation scaled by a norm near 1.
QUATERNIONS = st.one_of(
    st.lists(FLOATS, min_size=4, max_size=4),
    st.tuples(
        st.lists(st.floats(-1, 1), min_size=4, max_size=4),
        st.sampled_from([0.0, 0.5, 0.99, 0.9989, 0.9991, 1.0, 1.0009, 1.0011, 2.0, -1.0]),
    ).map(lambda a: (_unit_quaternion(a[0]) * a[1]).tolist()),
)


def _nearly_rigid(args: tuple[Sequence[float], Sequence[float], float, int]) -> list[list[float]]:
    quaternion, translation, noise, seed = args
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(_unit_quaternion(quaternion)).as_matrix()
    m[:3, 3] = translation
    m[:3] += noise * np.random.default_rng(seed).uniform(-1.0, 1.0, (3, 4))
    return m.tolist()


#: 4×4 pose matrices (and not): rigid up to noise, not rigid, any numbers, the wrong shape.
MATRICES = st.one_of(
    st.tuples(
        st.lists(st.floats(-1, 1), min_size=4, max_size=4),
        st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3),
        st.sampled_from([0.0, 1e-6, 1e-3, 4e-3, 6e-3, 1e-2, 0.5]),
        st.integers(0, 2**16),
    ).map(_nearly_rigid),
    st.sampled_from([m.tolist() for m, _ in NOT_RIGID.values()]),
    st.lists(st.lists(FLOATS, min_size=4, max_size=4), min_size=4, max_size=4),
    st.lists(st.lists(FLOATS, min_size=0, max_size=5), min_size=0, max_size=5),
)


def _file_damages(
    files: Sequence[str], images: Sequence[str], texts: Sequence[str], folders: Sequence[str]
) -> st.SearchStrategy[tuple[Any, ...]]:
    """Damages any dataset can take, by its files (relative paths), image and text files and folders."""
    anything = st.sampled_from([*files, *folders])
    a_file = st.sampled_from(files)
    return st.one_of(
        st.tuples(st.just("link_out"), st.sampled_from([*folders, *texts]), st.sampled_from(DECOYS), st.booleans()),
        st.tuples(st.just("delete"), anything),
        st.tuples(st.just("truncate"), a_file, st.integers(0, 400)),
        st.tuples(st.just("garbage"), a_file, st.binary(max_size=64)),
        st.tuples(st.just("flip"), a_file, st.integers(0, 10**6), st.integers(0, 255)),
        st.tuples(st.just("folder"), a_file),
        st.tuples(st.just("link_out"), anything, st.sampled_from(DECOYS), st.booleans()),
        st.tuples(st.just("link_in"), anything, anything),
        st.tuples(st.just("link_dangling"), anything),
        st.tuples(st.just("link_loop"), anything),
        st.tuples(
            st.just("image"),
            st.sampled_from(images),
            st.sampled_from(IMAGE_KINDS),
            st.sampled_from(IMAGE_SIZES),
            st.integers(0, 2**16),
        ),
        st.tuples(st.just("image_header"), st.sampled_from(images), st.sampled_from(HEADER_SIZES)),
        st.tuples(st.just("line"), st.sampled_from(texts), st.integers(0, 60), LINE_EDITS),
    )


# -- applying damages ---------------------------------------------------------------------------


def _inside(folder: Path, relative: str) -> Path | None:
    """``folder / relative`` when its parent is a folder that really lies inside ``folder`` (an
    earlier damage may have replaced a folder by a file or a link out, which a damage must never
    write through), else None."""
    path = folder / relative
    try:
        parent = path.parent.resolve(strict=True)
    except (OSError, RuntimeError):  # gone, or a link loop
        return None
    return path if parent.is_dir() and parent.is_relative_to(folder.resolve()) else None


def _remove(path: Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)


def _regular_bytes(path: Path) -> bytes | None:
    """The content of ``path`` when it is a plain file (not a link), else None."""
    return path.read_bytes() if path.is_file() and not path.is_symlink() else None


def _image_bytes(kind: tuple[str, str], size: tuple[int, int], seed: int) -> bytes:
    """An image file of ``kind`` (mode, format) and ``size`` with random pixels."""
    (mode, file_format), (width, height) = kind, size
    rng = np.random.default_rng(seed)
    if mode == "I;16":
        image = Image.fromarray(rng.integers(0, 2**16, (height, width), dtype=np.uint16))
    elif mode == "I":
        image = Image.fromarray(rng.integers(-(2**31), 2**31, (height, width), dtype=np.int32))
    elif mode == "F":
        image = Image.fromarray(rng.choice([np.nan, np.inf, -1.0, 1.5], (height, width)).astype(np.float32))
    elif mode == "I;16B":
        image = Image.new(mode, size)
    else:
        image = Image.fromarray(rng.integers(0, 256, (height, width, 3), dtype=np.uint8)).convert(mode)
    stream = io.BytesIO()
    image.save(stream, file_format)
    return stream.getvalue()


def _png_header(width: int, height: int) -> bytes:
    """A PNG signature and an IHDR chunk claiming ``width`` × ``height`` 16-bit grey, then no data."""
    body = b"IHDR" + struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + body + struct.pack(">I", zlib.crc32(body))


def _edited_lines(text: str, index: int, edit: tuple[Any, ...]) -> str:
    lines = text.splitlines()
    at = index % (len(lines) + 1)
    operation, *args = edit
    if operation == "insert":
        lines.insert(at, args[0])
    elif at < len(lines):
        if operation == "replace":
            lines[at] = args[0]
        elif operation == "cut":
            lines[at] = lines[at][: args[0]]
        elif operation == "drop":
            del lines[at]
        elif operation == "duplicate":
            lines.insert(at, lines[at])
        else:
            fields = lines[at].split()
            if fields:
                fields[args[0] % len(fields)] = args[1]
                lines[at] = " ".join(fields)
    return "\n".join(lines) + "\n"


#: A dataset's own damages: ``edit(folder, sandbox, damage)`` applies one to the copy in ``folder``.
DatasetEdits = Callable[[Path, Path, tuple[Any, ...]], None]


def _apply(folder: Path, sandbox: Path, damage: tuple[Any, ...], dataset_edits: DatasetEdits) -> None:
    """Apply one damage to the dataset copy in ``folder`` (never writing outside it)."""
    kind, target, *args = damage
    if kind not in _FILE_DAMAGES:
        dataset_edits(folder, sandbox, damage)
        return
    path = _inside(folder, target)
    if path is None:
        return
    if kind == "line":
        content = _regular_bytes(path)
        if content is not None:
            text = _edited_lines(content.decode("utf-8", "surrogateescape"), *args).replace(SANDBOX, str(sandbox))
            path.write_bytes(text.encode("utf-8", "surrogateescape"))
        return
    if kind in ("truncate", "flip"):
        content = _regular_bytes(path)
        if content is None:
            return
        if kind == "truncate":
            new = content[: args[0] % (len(content) + 1)]
        else:
            at = args[0] % max(1, len(content))
            new = content[:at] + bytes([args[1]]) + content[at + 1 :]
        path.write_bytes(new)
        return
    _remove(path)
    if kind == "garbage":
        path.write_bytes(args[0])
    elif kind == "folder":
        path.mkdir()
    elif kind == "link_out":
        decoy, absolute = args[0].replace(SANDBOX, str(sandbox)), args[1]
        relative = not absolute and decoy.startswith(str(sandbox))
        path.symlink_to(os.path.relpath(decoy, path.parent) if relative else decoy)
    elif kind == "link_in":
        path.symlink_to(os.path.relpath(folder / args[0], path.parent))
    elif kind == "link_dangling":
        path.symlink_to("no-such-file")
    elif kind == "link_loop":
        partner = path.with_name(path.name + ".loop")
        _remove(partner)
        partner.symlink_to(path.name)
        path.symlink_to(partner.name)
    elif kind == "image":
        path.write_bytes(_image_bytes(*args))
    elif kind == "image_header":
        path.write_bytes(_png_header(*args[0]))


#: The damages of :func:`_file_damages`; the others are the dataset's own (:data:`DatasetEdits`).
_FILE_DAMAGES = frozenset(
    {
        "delete",
        "truncate",
        "garbage",
        "flip",
        "folder",
        "link_out",
        "link_in",
        "link_dangling",
        "link_loop",
        "image",
        "image_header",
        "line",
    }
)


def _write_matrix(path: Path, rows: Sequence[Sequence[float]]) -> None:
    path.write_text("".join(" ".join(repr(float(v)) for v in row) + "\n" for row in rows))


# -- the check every reader target shares ---------------------------------------------------------


def _check_episode(episode: RecordedEpisode, folder: Path) -> None:
    """What a correct result is: frames inside the folder, rigid poses, a valid camera, and frames
    that read as the camera says."""
    k = episode.intrinsics
    assert len(episode) >= 1 and len(set(episode.frame_indices)) == len(episode)
    assert k.fx > 0 and k.fy > 0 and all(math.isfinite(v) for v in (k.fx, k.fy, k.cx, k.cy))
    root = folder.resolve()
    for recorded in episode.frames:
        assert recorded.rgb_path.resolve().is_relative_to(root) and recorded.depth_path.resolve().is_relative_to(root)
        check_rigid(recorded.world_T_cam.matrix, "pose", tol=1e-9)
        assert math.isfinite(recorded.time_s)
    for observation in episode:
        assert observation.rgb.shape == (k.height, k.width, 3) and observation.rgb.dtype == np.uint8
        assert observation.depth.shape == (k.height, k.width) and observation.depth.dtype == np.float32
        assert np.isfinite(observation.depth).all()


def _fuzz_reader(
    sandbox: Path,
    name: str,
    damages: st.SearchStrategy[tuple[Any, ...]],
    read: Callable[[Path], RecordedEpisode],
    dataset_edits: DatasetEdits,
) -> None:
    """Run the shared property over the template ``sandbox/template/name`` and ``damages``."""
    template = sandbox / "template" / name
    folder = sandbox / "case" / name

    @FUZZ
    @given(st.lists(damages, min_size=1, max_size=3))
    def check(case: list[tuple[Any, ...]]) -> None:
        if folder.exists():
            shutil.rmtree(folder)
        shutil.copytree(template, folder, symlinks=True)
        for damage in case:
            _apply(folder, sandbox, damage, dataset_edits)
        with recording_opens() as opened, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                _check_episode(read(folder), folder)
            except ObsGraphError:
                pass
        outside = paths_outside(opened, folder, sandbox)
        assert not outside, f"read outside {folder}: {outside}"

    check()


def _decoys(sandbox: Path, frames: Path, list_file: Path, pose_file: Path) -> None:
    """The files outside the dataset that damages point at: valid data, so a reader that follows a
    link out gets something it would happily read."""
    outside = sandbox / "outside"
    outside.mkdir()
    Image.fromarray(np.full((H, W, 3), 99, np.uint8)).save(outside / "rgb.png")
    Image.fromarray(np.full((H, W), 1500, np.uint16)).save(outside / "depth.png")
    shutil.copy(outside / "rgb.png", sandbox / "case" / "sibling.png")
    shutil.copy(list_file, outside / "list.txt")
    shutil.copy(pose_file, outside / "pose.txt")
    shutil.copytree(frames, outside / "frames")


def _relative_files(root: Path) -> tuple[list[str], list[str]]:
    files = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())
    folders = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_dir())
    return files, folders


# -- TUM RGB-D ------------------------------------------------------------------------------------

TUM_NAME = "rgbd_dataset_freiburg1_xyz"
TUM_RGB_TIMES = ("1305031102.000000", "1305031102.033000", "1305031102.066000")
TUM_DEPTH_TIMES = ("1305031102.005000", "1305031102.040000", "1305031102.070000")
TUM_POSES = (
    "1305031101.995000 1 2 3 0 0 0.7071067811865476 0.7071067811865476",
    "1305031102.030000 -1 0 0.5 0 0 0 1",
    "1305031102.068000 0.5 0.5 1 0.5 0.5 0.5 0.5",
)


@pytest.fixture(scope="module")
def tum_sandbox(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sandbox = tmp_path_factory.mktemp("hostile-tum")
    root = sandbox / "template" / TUM_NAME
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    (sandbox / "case").mkdir()
    header = "# timestamp filename\n"
    (root / "rgb.txt").write_text(header + "".join(f"{t} rgb/{t}.png\n" for t in TUM_RGB_TIMES))
    (root / "depth.txt").write_text(header + "".join(f"{t} depth/{t}.png\n" for t in TUM_DEPTH_TIMES))
    (root / "groundtruth.txt").write_text("# timestamp tx ty tz qx qy qz qw\n" + "\n".join(TUM_POSES) + "\n")
    for i, (rgb_time, depth_time) in enumerate(zip(TUM_RGB_TIMES, TUM_DEPTH_TIMES)):
        Image.fromarray(np.full((H, W, 3), 50 * i, np.uint8)).save(root / "rgb" / f"{rgb_time}.png")
        Image.fromarray(np.full((H, W), 5000 * (i + 1), np.uint16)).save(root / "depth" / f"{depth_time}.png")
    frames = sandbox / "all-frames"
    shutil.copytree(root / "rgb", frames)
    shutil.copytree(root / "depth", frames, dirs_exist_ok=True)
    _decoys(sandbox, frames, root / "rgb.txt", root / "groundtruth.txt")
    assert len(read_tum_rgbd_episode(root)) == 3
    return sandbox


def _tum_edits(folder: Path, sandbox: Path, damage: tuple[Any, ...]) -> None:
    """Put other numbers in the translation or the quaternion of a ``groundtruth.txt`` row."""
    kind, row, values = damage
    path = _inside(folder, "groundtruth.txt")
    content = None if path is None else _regular_bytes(path)
    if content is None:
        return
    lines = content.decode("utf-8", "surrogateescape").splitlines()
    at = 1 + row % len(TUM_POSES)  # after the comment line
    if at < len(lines):
        fields = lines[at].split()
        columns = slice(1, 4) if kind == "translation" else slice(4, 8)
        fields[columns] = [repr(float(v)) for v in values]
        lines[at] = " ".join(fields)
        path.write_bytes(("\n".join(lines) + "\n").encode("utf-8", "surrogateescape"))


@pytest.mark.slow
def test_a_damaged_tum_sequence_reads_or_is_a_typed_error_and_stays_inside(tum_sandbox: Path) -> None:
    files, folders = _relative_files(tum_sandbox / "template" / TUM_NAME)
    images = [f for f in files if f.endswith(".png")]
    texts = [f for f in files if f.endswith(".txt")]
    name_lines = st.tuples(
        st.just("line"),
        st.sampled_from(["rgb.txt", "depth.txt"]),
        st.integers(1, 3),
        st.tuples(st.just("field"), st.just(1), st.sampled_from(HOSTILE_NAMES)),
    )
    number_lines = st.tuples(
        st.just("line"),
        st.sampled_from(texts),
        st.integers(1, 3),
        st.tuples(st.just("field"), st.integers(0, 7), NUMBERS),
    )
    damages = st.one_of(
        _file_damages(files, images, texts, folders),
        name_lines,
        number_lines,
        st.tuples(st.just("quaternion"), st.integers(0, 2), QUATERNIONS),
        st.tuples(st.just("translation"), st.integers(0, 2), st.lists(FLOATS, min_size=3, max_size=3)),
    )
    _fuzz_reader(tum_sandbox, TUM_NAME, damages, read_tum_rgbd_episode, _tum_edits)


# -- 7-Scenes -------------------------------------------------------------------------------------

SEVEN_NAME = "redkitchen-seq-01"
SEVEN_FRAMES = (0, 4, 8)
#: Extra files a damaged 7-Scenes folder may hold: other frame numbers, a clash with frame 0, one
#: at the top level (which then looks like the frames folder), Unicode digits, a huge number.
SEVEN_EXTRA_NAMES = (
    "frames/frame-000012.pose.txt",
    "frames/frame-0.pose.txt",
    "frames/frame-000004.pose.txt.bak",
    "frame-000000.pose.txt",
    "frames/frame-\u0663.pose.txt",
    "frames/frame-" + "9" * 30 + ".pose.txt",
    "frames/frame-000012.depth.png",
    "frames/frame-000012.color.jpg",
)


@pytest.fixture(scope="module")
def seven_sandbox(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sandbox = tmp_path_factory.mktemp("hostile-7scenes")
    root = sandbox / "template" / SEVEN_NAME
    (root / "frames").mkdir(parents=True)
    (sandbox / "case").mkdir()
    for number in SEVEN_FRAMES:
        stem = root / "frames" / f"frame-{number:06d}"
        Image.fromarray(np.full((H, W, 3), (200, 30, 30), np.uint8)).save(f"{stem}.color.jpg")
        Image.fromarray(np.full((H, W), 1500 + number, np.uint16)).save(f"{stem}.depth.png")
        pose = np.eye(4)
        pose[:3, 3] = (0.1 * number, 0.2, 0.3)
        _write_matrix(Path(f"{stem}.pose.txt"), pose)
    _write_matrix(root / "camera-intrinsics.txt", [[5.0, 0, 4.0], [0, 5.0, 3.0], [0, 0, 1]])
    _write_matrix(root / "gravity-direction.txt", [[0.0, 2.0, 0.0]])
    _decoys(sandbox, root / "frames", root / "camera-intrinsics.txt", root / "frames" / "frame-000000.pose.txt")
    assert len(read_7scenes_episode(root)) == 3
    return sandbox


def _seven_edits(folder: Path, sandbox: Path, damage: tuple[Any, ...]) -> None:
    """Write a matrix file (a pose, the camera, gravity) or add an extra frame file."""
    kind, target, value = damage
    path = _inside(folder, target)
    if path is None:
        return
    _remove(path)
    if kind == "matrix":
        _write_matrix(path, value)
    elif value == "pose":
        _write_matrix(path, np.eye(4))
    elif value == "link":
        path.symlink_to(sandbox / "outside" / "pose.txt")
    else:
        path.write_bytes(_image_bytes(("I;16", "PNG"), (W, H), 0) if value == "depth" else b"")


@pytest.mark.slow
def test_a_damaged_7scenes_sequence_reads_or_is_a_typed_error_and_stays_inside(seven_sandbox: Path) -> None:
    files, folders = _relative_files(seven_sandbox / "template" / SEVEN_NAME)
    images = [f for f in files if f.endswith((".png", ".jpg"))]
    texts = [f for f in files if f.endswith(".txt")]
    poses = [f for f in files if f.endswith(".pose.txt")]
    damages = st.one_of(
        _file_damages(files, images, texts, folders),
        st.tuples(st.just("matrix"), st.sampled_from(poses), MATRICES),
        st.tuples(
            st.just("matrix"),
            st.just("camera-intrinsics.txt"),
            st.one_of(
                st.lists(st.lists(FLOATS, min_size=3, max_size=3), min_size=3, max_size=3),
                st.sampled_from(
                    [
                        [[0.0, 0, 4], [0, 5, 3], [0, 0, 1]],
                        [[-5.0, 0, 4], [0, 5, 3], [0, 0, 1]],
                        [[5.0, 0.5, 4], [0, 5, 3], [0, 0, 1]],
                        np.eye(4).tolist(),
                    ]
                ),
            ),
        ),
        st.tuples(
            st.just("matrix"),
            st.just("gravity-direction.txt"),
            st.lists(st.lists(FLOATS, min_size=0, max_size=4), min_size=1, max_size=2),
        ),
        st.tuples(
            st.just("extra"), st.sampled_from(SEVEN_EXTRA_NAMES), st.sampled_from(["pose", "link", "depth", "empty"])
        ),
    )
    _fuzz_reader(seven_sandbox, SEVEN_NAME, damages, read_7scenes_episode, _seven_edits)


# -- OpenEQA questions ------------------------------------------------------------------------------

OPENEQA_RECORDS = [
    {
        "question": "What is the white object on the wall above the TV?",
        "answer": "Air conditioning unit",
        "category": "object recognition",
        "question_id": "f2e82760-5c3c-41b1-88b6-85921b9e7b32",
        "episode_history": "hm3d-v0/000-hm3d-BFRyYbPCCPE",
    },
    {
        "question": "Where is the mirror?",
        "answer": "Next to the staircase",
        "category": "object localization",
        "question_id": "501c3264-ca08-487d-a038-0e83968359f6",
        "episode_history": "hm3d-v0/001-hm3d-TPhiubUHKcP",
        "extra_answers": ["By the stairs", "On the wall", "In the hallway", "Near the door"],
    },
    {
        "question": "What colour is the sofa?",
        "answer": "Grey",
        "category": "attribute recognition",
        "question_id": "0a1b2c3d-0000-4000-8000-000000000000",
        "episode_history": "scannet-v0/002-scannet-scene0709_00",
    },
]
OPENEQA_TEXT = json.dumps(OPENEQA_RECORDS, indent=1)
#: Episode-history names that would lead a run out of OpenEQA's ``frames/`` folder, and near misses.
HOSTILE_HISTORIES = (
    "../../outside",
    "/etc",
    "hm3d-v0/../../..",
    "..",
    ".",
    "",
    "C:/frames",
    "C:scene",
    "\\\\host\\share",
    "hm3d-v0\\..\\..\\x",
    "hm3d-v0//000",
    "hm3d-v0/./000",
    "~",
    "a\x00b",
    "hm3d-v0/000/",
    "/",
    "hm3d-v0/.../x",
    "..hidden/x",
)
#: Hostile documents as raw bytes.
HOSTILE_BYTES = (
    b"",
    b"\xef\xbb\xbf" + OPENEQA_TEXT.encode(),
    OPENEQA_TEXT.encode("utf-16"),
    b"[" * 100_000 + b"]" * 100_000,
    b'[{"question": NaN}]',
    b"[1e99999]",
    b'[{"question_id": "\\ud800"}]',
    b"\xff\xfe\x00",
    OPENEQA_TEXT.replace('"question": "Where', '"question": "x", "question": "Where').encode(),
    OPENEQA_TEXT.replace("Grey", "Gr\\u0000ey").encode(),
    OPENEQA_TEXT.replace("Grey", "Gr\\ud83dey").encode(),
    b"[" + b"1," * 50_000 + b"1]",
    ("[" + json.dumps(OPENEQA_RECORDS[0]) + ",").encode(),
)
HOSTILE_VALUES = st.one_of(
    JSON_VALUES,
    st.sampled_from(HOSTILE_HISTORIES),
    st.integers(10**4, 3 * 10**5).map(lambda n: "x" * n),
    st.sampled_from(["\ud800", "\u202e", "\x00", "a" * 10 + "\udfff", list(EQA_CATEGORIES), {"nested": [[[[]]]]}]),
)


def _one_field(change: tuple[int, str, str]) -> str:
    """The question file with one string field of one record replaced."""
    index, key, value = change
    records = [dict(r) for r in OPENEQA_RECORDS]
    records[index][key] = value
    return json.dumps(records)


def _openeqa_file(folder: Path, case: tuple[Any, ...]) -> Path:
    """Write a damaged question file into ``folder``; returns its path."""
    kind, payload = case
    if kind == "gzip":  # the valid file compressed, then cut short by ``cut`` bytes and one byte changed
        path = folder / "open-eqa-v0.json.gz"
        data = gzip.compress(OPENEQA_TEXT.encode(), mtime=0)
        cut, flip = payload
        data = data[: len(data) - cut]
        if flip is not None:
            at = flip[0] % len(data)
            data = data[:at] + bytes([flip[1]]) + data[at + 1 :]
        path.write_bytes(data)
        return path
    path = folder / "open-eqa-v0.json"
    path.write_bytes(payload if kind == "bytes" else payload.encode("utf-8", "surrogatepass"))
    return path


@pytest.mark.slow
def test_a_damaged_openeqa_question_file_loads_or_is_a_typed_error(tmp_path_factory: pytest.TempPathFactory) -> None:
    sandbox = tmp_path_factory.mktemp("hostile-openeqa")
    folder = sandbox / "open-eqa"
    folder.mkdir()
    texts = damaged(OPENEQA_TEXT, HOSTILE_VALUES)
    cases = st.one_of(
        st.tuples(st.just("text"), texts),
        st.tuples(
            st.just("text"),
            st.tuples(
                st.integers(0, 2),
                st.sampled_from(["episode_history", "question_id", "question", "answer"]),
                st.sampled_from(HOSTILE_HISTORIES) | st.text(max_size=20),
            ).map(_one_field),
        ),
        st.tuples(st.just("bytes"), st.sampled_from(HOSTILE_BYTES) | st.binary(max_size=200)),
        st.tuples(
            st.just("gzip"),
            st.tuples(
                st.sampled_from([0, 1, 8, 100]), st.none() | st.tuples(st.integers(0, 10**6), st.integers(0, 255))
            ),
        ),
    )

    @FUZZ
    @given(cases)
    def check(case: tuple[Any, ...]) -> None:
        for old in folder.iterdir():
            old.unlink()
        path = _openeqa_file(folder, case)
        with recording_opens() as opened:
            try:
                questions = load_openeqa_questions(path)
            except ObsGraphError:
                questions = None
        assert not paths_outside(opened, folder, sandbox)
        if questions is None:
            return
        assert len({q.question_id for q in questions}) == len(questions)
        for q in questions:
            assert all(isinstance(v, str) for v in (q.question_id, q.question, q.answer, q.episode_history))
            assert q.question_id and q.category in EQA_CATEGORIES
            assert isinstance(q.extra_answers, tuple) and all(isinstance(a, str) for a in q.extra_answers)
            contained_path(sandbox / "frames", q.episode_history, "episode history")  # cannot lead out of frames/

    check()
