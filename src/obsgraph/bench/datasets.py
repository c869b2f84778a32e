"""Benchmark data: OpenEQA questions (EM-EQA), A-EQA with 3D-Mem's start poses, GOAT-Bench episodes.

The files are parsed with strict pydantic models (unknown fields, wrong types and missing fields
are :class:`~obsgraph.core.FormatError` naming the file and the field) and turned into frozen
records in DESIGN §3 conventions. Formats and provenance: ``../shared/reference/benchmarks.md``
§2, §4 and §7.1; the files live under ``../shared/data`` (see :data:`AEQA_QUESTION_FILES`).

Coordinates
    HM3D / Habitat worlds are y-up; ours is z-up. Points map as ``(x, y, z) -> (x, -z, y)``
    (:data:`~obsgraph.envs.recorded.openeqa.WORLD_R_HABITAT`, a +90° turn about x). A Habitat
    agent looks along its body's −z axis, so a heading is the direction
    ``WORLD_R_HABITAT · R(q) · (0, 0, −1)`` projected on the floor, measured counter-clockwise
    from +x: an agent turned by θ about Habitat's +y has yaw ``θ + π/2`` here. Goal images are
    full camera poses (pitch included) converted by
    :func:`~obsgraph.envs.recorded.openeqa.world_T_cam_from_habitat`.

Quaternion order differs per file (both checked on the data):
    * 3D-Mem's ``aeqa_questions-*.json`` ``rotation`` is ``[w, x, y, z]`` (read with
      ``quaternion.quaternion(*rot)``; all 184 are pure yaw, e.g. ``[0.9078, 0, 0.4194, 0]``);
    * GOAT-Bench ``start_rotation``, view-point and image-goal rotations are ``[x, y, z, w]``
      (Habitat's ``quat_from_coeffs``; e.g. ``[0, 0.03233, 0, -0.99948]``).

Heights
    Start positions and view points are agent positions on the navigation mesh, i.e. on the
    floor the agent stands on (3D-Mem uses the start's height as ``floor_height``), not at camera
    height. HM3D scenes have arbitrary origins and several floors: GOAT start heights range over
    −14.9…4.6 m and A-EQA's over −3.5…3.5 m. In the 23 scenes both benchmarks share, every A-EQA
    start lies within 0.29 m (median 0.05 m) of a GOAT navigation-mesh height of that scene, and a
    GOAT start is at a view-point height of its episode (within 0.05 m). Image goals are camera
    positions, 0.8–1.5 m (median 1.15 m) above their object's view points.
"""

from __future__ import annotations

import gzip
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Annotated, Literal, TypeVar, get_args

import numpy as np
import pydantic
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.geometry import Intrinsics, Pose, base_pose
from obsgraph.core.paths import relative_name
from obsgraph.envs.recorded.openeqa import WORLD_R_HABITAT, world_T_cam_from_habitat

__all__ = [
    "EQA_CATEGORIES",
    "AEQA_QUESTION_FILES",
    "GOAT_KINDS",
    "GOATKind",
    "EQACategory",
    "AEQASubset",
    "GOAT_MAX_DESCRIPTION_WORDS",
    "EQAQuestion",
    "AEQAEpisode",
    "GOATGoal",
    "GOATImageGoal",
    "GOATSubtask",
    "GOATEpisode",
    "load_openeqa_questions",
    "load_llm_match_marks",
    "load_aeqa",
    "load_goat_episodes",
    "world_position_from_habitat",
    "world_yaw_from_habitat_quaternion",
]

#: The type of :attr:`EQAQuestion.category` in parsed files: the seven OpenEQA categories.
EQACategory = Literal[
    "object recognition",
    "object localization",
    "attribute recognition",
    "object state recognition",
    "spatial understanding",
    "functional reasoning",
    "world knowledge",
]
#: The seven OpenEQA question categories.
EQA_CATEGORIES: tuple[str, ...] = get_args(EQACategory)

#: A-EQA question files with start poses, relative to the shared data root. ``"184"`` is the
#: official OpenEQA subset (3D-Mem's copy with start poses); ``"41"`` is 3D-Mem's quick subset
#: (not official); ``"177"`` (184 minus 7 other-floor questions) and ``"46"`` are fork subsets.
AEQA_QUESTION_FILES: dict[str, str] = {
    "184": "open-eqa/3d-mem/aeqa_questions-184.json",
    "41": "open-eqa/3d-mem/aeqa_questions-41.json",
    "177": "3dmem/aeqa_questions-177.json",
    "46": "3dmem/aeqa_questions-46.json",
}
#: The A-EQA question lists :func:`load_aeqa` knows (keys of :data:`AEQA_QUESTION_FILES`).
AEQASubset = Literal["184", "41", "177", "46"]
_OPENEQA_FILE = "open-eqa/open-eqa-v0.json"
_OFFICIAL_184_IDS_FILE = "open-eqa/open-eqa-v0-184-questions.json"
_PATH_LENGTHS_FILE = "open-eqa/3d-mem/gt_path_length.json"

#: How a GOAT-Bench subtask names its goal: a category, a language description or an image.
GOATKind = Literal["object", "description", "image"]
#: GOAT-Bench subtask kinds, in the order reports list them.
GOAT_KINDS: tuple[str, ...] = get_args(GOATKind)
#: Description subtasks whose ``lang_desc`` has more words are dropped (official loader and 3D-Mem).
GOAT_MAX_DESCRIPTION_WORDS = 55


# -- coordinate conversion ------------------------------------------------------------------


def world_position_from_habitat(position_habitat: ArrayLike) -> NDArray[np.float64]:
    """Map ``(..., 3)`` Habitat (y-up) points to our z-up world: ``(x, y, z) -> (x, -z, y)``."""
    p = np.asarray(position_habitat, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise FormatError(f"positions must have a trailing axis of 3, got shape {p.shape}")
    return p @ WORLD_R_HABITAT.T


def world_yaw_from_habitat_quaternion(quat_xyzw: ArrayLike) -> NDArray[np.float64]:
    """Headings (radians, counter-clockwise from +x in our world) of Habitat agent rotations.

    Args:
        quat_xyzw: ``(..., 4)`` Habitat rotations in ``(x, y, z, w)`` order.

    Returns:
        ``(...)`` yaw of the agent's forward axis (its body −z) projected on the floor, in
        ``[−π, π]``; a rotation by θ about Habitat's +y gives ``θ + π/2`` (wrapped).
    """
    q = np.asarray(quat_xyzw, dtype=np.float64)
    if q.shape[-1:] != (4,) or not np.isfinite(q).all() or (np.linalg.norm(q, axis=-1) < 1e-9).any():
        raise FormatError(f"not (x, y, z, w) quaternions: shape {q.shape}")
    forward_habitat = Rotation.from_quat(q.reshape(-1, 4)).apply([0.0, 0.0, -1.0])
    forward = forward_habitat @ WORLD_R_HABITAT.T
    return np.arctan2(forward[:, 1], forward[:, 0]).reshape(q.shape[:-1])


def _xyz(values: NDArray[np.float64]) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def _readonly(values: ArrayLike, shape_tail: tuple[int, ...], name: str) -> NDArray[np.float64]:
    array = np.array(values, dtype=np.float64)
    if array.ndim != 1 + len(shape_tail) or array.shape[1:] != shape_tail:
        raise FormatError(f"{name} must have shape (N, {', '.join(map(str, shape_tail))}), got {array.shape}")
    array.setflags(write=False)
    return array


# -- records --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class EQAQuestion:
    """One OpenEQA question.

    Attributes:
        question_id: the dataset's UUID.
        question: the free-form question.
        answer: the human reference answer.
        category: one of :data:`EQA_CATEGORIES`.
        episode_history: the episode folder relative to OpenEQA's ``data/frames/``, e.g.
            ``"hm3d-v0/000-hm3d-BFRyYbPCCPE"`` or ``"scannet-v0/002-scannet-scene0709_00"``.
        extra_answers: further accepted answers (the 4 given for "object localization"
            questions; empty otherwise). LLM-Match uses the ``mmbench-extra`` prompt when present.
    """

    question_id: str
    question: str
    answer: str
    category: str
    episode_history: str
    extra_answers: tuple[str, ...] = ()

    @property
    def source(self) -> str | None:
        """``"hm3d"`` or ``"scannet"`` from the episode folder's prefix, else None (demo data)."""
        prefix = self.episode_history.split("/", 1)[0].split("-", 1)[0]
        return prefix if prefix in ("hm3d", "scannet") else None


@dataclass(frozen=True, slots=True)
class AEQAEpisode:
    """An A-EQA question with the start pose 3D-Mem explores from.

    Attributes:
        question: the OpenEQA record (text from ``open-eqa-v0.json``).
        scene_id: the HM3D scene folder, e.g. ``"00826-BFRyYbPCCPE"``.
        start_position: the start ``(x, y, z)`` in our z-up world (metres), on the floor.
        start_yaw: the start heading (radians, counter-clockwise from +x).
        reference_path_length_m: the human episode-history trajectory length used by LLM-SPL
            (3D-Mem's ``gt_path_length.json``; one value per scene).
    """

    question: EQAQuestion
    scene_id: str
    start_position: tuple[float, float, float]
    start_yaw: float
    reference_path_length_m: float

    @property
    def floor_z_m(self) -> float:
        """Height of the floor the agent starts on (3D-Mem's ``floor_height``), metres."""
        return self.start_position[2]

    @property
    def scene_hash(self) -> str:
        """The HM3D scene hash, e.g. ``"BFRyYbPCCPE"``."""
        return self.scene_id.rsplit("-", 1)[-1]

    @property
    def start_pose(self) -> Pose:
        """The start as a z-up base pose ``world_T_base`` (see :func:`base_pose`)."""
        return base_pose(self.start_position, self.start_yaw)


@dataclass(frozen=True, slots=True, eq=False)
class GOATGoal:
    """One goal object instance of GOAT-Bench, in our z-up world.

    Attributes:
        object_id: the instance id, ``"<category>_<HM3D semantic id>"`` (e.g. ``"freezer_2"``).
        category: the object category.
        position: the object's centre ``(x, y, z)``, metres.
        view_positions: ``(N, 3)`` agent positions on the floor from which the object is in view
            (success and SPL are measured to the nearest of them), metres.
        view_yaws: ``(N,)`` agent headings at those view points (facing the object), radians.
        view_ious: ``(N,)`` the dataset's visibility score of the object from each view point.
        description: the instance's language description (``lang_desc``), when it has one.
    """

    object_id: str
    category: str
    position: tuple[float, float, float]
    view_positions: NDArray[np.float64]
    view_yaws: NDArray[np.float64]
    view_ious: NDArray[np.float64]
    description: str | None = None

    def __post_init__(self) -> None:
        positions = _readonly(self.view_positions, (3,), "view_positions")
        yaws = np.array(self.view_yaws, dtype=np.float64)
        ious = np.array(self.view_ious, dtype=np.float64)
        if len(positions) == 0 or yaws.shape != (len(positions),) or ious.shape != (len(positions),):
            raise FormatError(
                f"goal {self.object_id}: needs N >= 1 view points with N yaws and N ious, got "
                f"{positions.shape}, {yaws.shape}, {ious.shape}"
            )
        yaws.setflags(write=False)
        ious.setflags(write=False)
        object.__setattr__(self, "view_positions", positions)
        object.__setattr__(self, "view_yaws", yaws)
        object.__setattr__(self, "view_ious", ious)


@dataclass(frozen=True, slots=True, eq=False)
class GOATImageGoal:
    """The camera that renders an image subtask's goal picture (official GOAT-Bench sensor).

    Attributes:
        world_T_cam: the goal camera (OpenCV axes, our z-up world).
        hfov_deg: its horizontal field of view, degrees.
        width_px: image width, pixels.
        height_px: image height, pixels.
        frame_coverage: fraction of the image the object covers (dataset value).
        object_coverage: fraction of the object inside the image (dataset value).
    """

    world_T_cam: Pose
    hfov_deg: float
    width_px: int
    height_px: int
    frame_coverage: float
    object_coverage: float

    @property
    def intrinsics(self) -> Intrinsics:
        """Square-pixel intrinsics of the goal camera."""
        return Intrinsics.from_hfov(self.width_px, self.height_px, self.hfov_deg)


@dataclass(frozen=True, slots=True, eq=False)
class GOATSubtask:
    """One subtask of a GOAT-Bench episode.

    Attributes:
        kind: ``"object"`` (find any instance of ``category``), ``"description"`` (the instance
            described by ``description``) or ``"image"`` (the instance shown by ``image_goal``).
        category: the goal category.
        goals: the goal instances: every instance of the category for ``"object"`` (plus those
            of its ``children_object_categories``, none in val_unseen), the single instance
            ``object_id`` otherwise.
        object_id: the goal instance of description and image subtasks.
        description: the language goal of description subtasks.
        image_goal: the goal camera of image subtasks, ``image_goals[image_goal_index]``.
            3D-Mem ignores it and renders from ``goals[0]``'s first view point with its own camera
            (``goals[0].view_positions[0]``, ``goals[0].view_yaws[0]``).
        image_goal_index: the index into the instance's ``image_goals`` (image subtasks).
    """

    kind: GOATKind
    category: str
    goals: tuple[GOATGoal, ...]
    object_id: str | None = None
    description: str | None = None
    image_goal: GOATImageGoal | None = None
    image_goal_index: int | None = None

    @property
    def view_positions(self) -> NDArray[np.float64]:
        """``(M, 3)`` view points of all goal instances (success is measured to the nearest)."""
        return np.concatenate([goal.view_positions for goal in self.goals], axis=0)


@dataclass(frozen=True, slots=True, eq=False)
class GOATEpisode:
    """A GOAT-Bench episode: a start pose and 5–10 subtasks done in sequence.

    Attributes:
        scene_id: the HM3D scene folder, e.g. ``"00877-4ok3usBNeis"``.
        episode_id: the episode's id in its scene file (0–9 in val_unseen).
        start_position: the start ``(x, y, z)`` in our z-up world (metres), on the floor.
        start_yaw: the start heading (radians, counter-clockwise from +x).
        subtasks: the subtasks in order.
        scene_path: the dataset's scene path, e.g. ``"hm3d/val//00877-4ok3usBNeis/4ok3usBNeis.basis.glb"``.
    """

    scene_id: str
    episode_id: int
    start_position: tuple[float, float, float]
    start_yaw: float
    subtasks: tuple[GOATSubtask, ...]
    scene_path: str

    @property
    def scene_hash(self) -> str:
        """The HM3D scene hash, e.g. ``"4ok3usBNeis"``."""
        return self.scene_id.rsplit("-", 1)[-1]

    @property
    def start_pose(self) -> Pose:
        """The start as a z-up base pose ``world_T_base`` (see :func:`base_pose`)."""
        return base_pose(self.start_position, self.start_yaw)


# -- parsing models (outside data) ----------------------------------------------------------


class _Strict(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", strict=True, frozen=True)


_NonEmptyStr = Annotated[str, pydantic.StringConstraints(min_length=1)]
_Finite = Annotated[float, pydantic.Field(allow_inf_nan=False)]
_Vec3 = tuple[_Finite, _Finite, _Finite]


def _episode_folder(text: str) -> str:
    """An ``episode_history`` that cannot lead out of OpenEQA's ``frames/`` folder (:func:`relative_name`)."""
    try:
        return relative_name(text, "episode_history")
    except FormatError as exc:
        raise ValueError(str(exc)) from exc


_EpisodeFolder = Annotated[str, pydantic.AfterValidator(_episode_folder)]
_Quat = tuple[_Finite, _Finite, _Finite, _Finite]


class _OpenEQARecord(_Strict):
    question: str
    answer: str
    category: EQACategory
    question_id: _NonEmptyStr
    episode_history: _EpisodeFolder
    extra_answers: tuple[str, ...] = ()


class _AEQARecord(_Strict):
    question: str
    answer: str
    category: EQACategory
    question_id: _NonEmptyStr
    episode_history: Annotated[str, pydantic.StringConstraints(pattern=r"^\d{5}-[A-Za-z0-9]+$")]
    position: _Vec3
    rotation: _Quat
    object_id: str | None = None
    class_: str | None = pydantic.Field(default=None, alias="class")
    extra_answers: tuple[str, ...] = ()


class _AgentState(_Strict):
    position: _Vec3
    rotation: _Quat


class _ViewPoint(_Strict):
    agent_state: _AgentState
    iou: float


class _ImageGoal(_Strict):
    position: _Vec3
    rotation: _Quat
    hfov: Annotated[float, pydantic.Field(gt=0.0, lt=180.0)]
    image_dimensions: tuple[pydantic.PositiveInt, pydantic.PositiveInt]
    frame_coverage: float
    object_coverage: float


class _GoalInstance(_Strict):
    object_category: _NonEmptyStr
    object_id: _NonEmptyStr
    position: _Vec3
    view_points: Annotated[tuple[_ViewPoint, ...], pydantic.Field(min_length=1)]
    children_object_categories: tuple[str, ...] = ()
    lang_desc: str | None = None
    image_goals: tuple[_ImageGoal, ...] = ()


_Task = (
    tuple[_NonEmptyStr, Literal["object"], None]
    | tuple[_NonEmptyStr, Literal["description"], _NonEmptyStr]
    | tuple[_NonEmptyStr, Literal["image"], _NonEmptyStr, pydantic.NonNegativeInt]
)


class _GOATEpisodeRecord(_Strict):
    episode_id: int
    start_position: _Vec3
    start_rotation: _Quat
    scene_id: _NonEmptyStr
    scene_dataset_config: str
    tasks: Annotated[tuple[_Task, ...], pydantic.Field(min_length=1)]


class _GOATSceneFile(_Strict):
    episodes: tuple[_GOATEpisodeRecord, ...]
    goals: dict[str, Annotated[tuple[_GoalInstance, ...], pydantic.Field(min_length=1)]]


_T = TypeVar("_T")
_OPENEQA_FILE_ADAPTER = pydantic.TypeAdapter(tuple[_OpenEQARecord, ...])
_AEQA_FILE_ADAPTER = pydantic.TypeAdapter(tuple[_AEQARecord, ...])
_IDS_ADAPTER = pydantic.TypeAdapter(tuple[_NonEmptyStr, ...])
_PATH_LENGTHS_ADAPTER = pydantic.TypeAdapter(dict[str, Annotated[float, pydantic.Field(gt=0.0, allow_inf_nan=False)]])
_GOAT_FILE_ADAPTER = pydantic.TypeAdapter(_GOATSceneFile)
_MARKS_ADAPTER = pydantic.TypeAdapter(dict[str, Annotated[int, pydantic.Field(ge=1, le=5, strict=True)]])


def _read_bytes(path: Path) -> bytes:
    try:
        if path.name.endswith(".gz"):
            with gzip.open(path, "rb") as stream:
                return stream.read()
        return path.read_bytes()
    except FileNotFoundError as exc:
        raise FormatError(f"{path}: file not found") from exc
    except (OSError, EOFError, zlib.error) as exc:  # zlib.error: a damaged .gz stream
        raise FormatError(f"{path}: cannot be read ({exc})") from exc


def _parse(adapter: pydantic.TypeAdapter[_T], path: Path) -> _T:
    """Validate a JSON file; a malformed one raises FormatError naming the file and the fields."""
    try:
        return adapter.validate_json(_read_bytes(path))
    except pydantic.ValidationError as exc:
        problems = [
            f"{''.join(f'[{p}]' if isinstance(p, int) else f'.{p}' for p in error['loc']).lstrip('.') or '<root>'}: "
            f"{error['msg']}"
            for error in exc.errors(include_url=False)[:3]
        ]
        more = f" (and {exc.error_count() - 3} more)" if exc.error_count() > 3 else ""
        raise FormatError(f"{path}: {'; '.join(problems)}{more}") from exc


def _question(record: _OpenEQARecord) -> EQAQuestion:
    return EQAQuestion(
        question_id=record.question_id,
        question=record.question,
        answer=record.answer,
        category=record.category,
        episode_history=record.episode_history,
        extra_answers=record.extra_answers,
    )


def _unique_ids(ids: Iterable[str], path: Path) -> None:
    seen: set[str] = set()
    for question_id in ids:
        if question_id in seen:
            raise FormatError(f"{path}: question_id {question_id} appears twice")
        seen.add(question_id)


# -- OpenEQA --------------------------------------------------------------------------------


def load_openeqa_questions(path: str | Path) -> list[EQAQuestion]:
    """Read an OpenEQA question file (``open-eqa-v0.json``: 1,636 questions; or the demo file).

    Raises:
        FormatError: not a JSON list of question records, an unknown category, an unknown
            field, a repeated ``question_id``, or an ``episode_history`` that could lead out of
            OpenEQA's ``frames/`` folder (absolute, or with a ``..`` part: :func:`relative_name`).
    """
    source = Path(path)
    records = _parse(_OPENEQA_FILE_ADAPTER, source)
    _unique_ids((r.question_id for r in records), source)
    return [_question(r) for r in records]


def load_llm_match_marks(path: str | Path) -> dict[str, int]:
    """Read an OpenEQA metrics file ``{question_id: mark}`` (judge marks 1–5), e.g. 3D-Mem's
    ``open-eqa-184-gpt-4o-1234-metrics.json``: the blind LLM's marks that A-EQA uses for the
    questions an agent leaves unanswered.

    Raises:
        FormatError: not a JSON object of integer marks in 1..5.
    """
    marks = _parse(_MARKS_ADAPTER, Path(path))
    return dict(marks)


# -- A-EQA ----------------------------------------------------------------------------------


def load_aeqa(
    data_root: str | Path | None = None,
    subset: AEQASubset = "184",
    *,
    questions_path: str | Path | None = None,
    path_lengths_path: str | Path | None = None,
    openeqa_path: str | Path | None = None,
    official_ids_path: str | Path | None = None,
) -> list[AEQAEpisode]:
    """Load A-EQA episodes: OpenEQA questions joined with 3D-Mem's start poses and path lengths.

    Args:
        data_root: the shared data folder (holding ``open-eqa/`` and ``3dmem/``); each file
            defaults to its place there. None requires the three explicit paths.
        subset: which question list (:data:`AEQA_QUESTION_FILES`).
        questions_path: 3D-Mem's ``aeqa_questions-<subset>.json`` (start ``position`` y-up,
            ``rotation`` ``[w, x, y, z]``, ``episode_history`` = HM3D folder).
        path_lengths_path: 3D-Mem's ``gt_path_length.json`` (question id -> metres).
        openeqa_path: ``open-eqa-v0.json``; question texts must agree with it, and the
            episode's :class:`EQAQuestion` is its record (OpenEQA ``episode_history``).
        official_ids_path: ``open-eqa-v0-184-questions.json``; for subset ``"184"`` the question
            ids must be exactly these (checked when the file is given or under ``data_root``).

    Returns:
        The episodes in the question file's order.

    Raises:
        ConfigError: an unknown subset, or a missing path with no ``data_root``.
        FormatError: a malformed file, a question missing from ``open-eqa-v0.json`` or
            disagreeing with it, a missing path length, another scene than the OpenEQA episode's,
            or ids differing from the official 184.
    """
    if subset not in AEQA_QUESTION_FILES:
        raise ConfigError(f"unknown A-EQA subset {subset!r}; known: {sorted(AEQA_QUESTION_FILES)}")
    root = None if data_root is None else Path(data_root)

    def resolve(explicit: str | Path | None, relative: str, name: str) -> Path:
        if explicit is not None:
            return Path(explicit)
        if root is None:
            raise ConfigError(f"load_aeqa needs data_root or {name}")
        return root / relative

    questions_file = resolve(questions_path, AEQA_QUESTION_FILES[subset], "questions_path")
    lengths_file = resolve(path_lengths_path, _PATH_LENGTHS_FILE, "path_lengths_path")
    openeqa_file = resolve(openeqa_path, _OPENEQA_FILE, "openeqa_path")

    records = _parse(_AEQA_FILE_ADAPTER, questions_file)
    _unique_ids((r.question_id for r in records), questions_file)
    if subset == "184":
        ids_file = Path(official_ids_path) if official_ids_path is not None else None
        if ids_file is None and root is not None and (root / _OFFICIAL_184_IDS_FILE).is_file():
            ids_file = root / _OFFICIAL_184_IDS_FILE
        if ids_file is not None:
            official_ids = _parse(_IDS_ADAPTER, ids_file)
            official = set(official_ids)
            ours = {r.question_id for r in records}
            if ours != official:
                raise FormatError(
                    f"{questions_file}: its {len(ours)} question ids are not the official {len(official)} of "
                    f"{ids_file} ({len(ours - official)} extra, {len(official - ours)} missing)"
                )
    lengths = _parse(_PATH_LENGTHS_ADAPTER, lengths_file)
    official_questions = {q.question_id: q for q in load_openeqa_questions(openeqa_file)}

    positions = world_position_from_habitat([r.position for r in records]) if records else np.zeros((0, 3))
    rotations_wxyz = np.array([r.rotation for r in records], dtype=np.float64).reshape(-1, 4)
    yaws = world_yaw_from_habitat_quaternion(rotations_wxyz[:, [1, 2, 3, 0]]) if records else np.zeros(0)
    episodes = []
    for index, record in enumerate(records):
        where = f"{questions_file}: record {index} ({record.question_id})"
        question = official_questions.get(record.question_id)
        if question is None:
            raise FormatError(f"{where}: question_id not in {openeqa_file}")
        for field in ("question", "answer", "category", "extra_answers"):
            if getattr(question, field) != getattr(record, field):
                raise FormatError(f"{where}: field {field!r} differs from {openeqa_file}")
        scene_hash = record.episode_history.split("-", 1)[1]
        if question.episode_history.rsplit("-", 1)[-1] != scene_hash:
            raise FormatError(
                f"{where}: episode_history {record.episode_history} is not the scene of OpenEQA's "
                f"{question.episode_history}"
            )
        if record.question_id not in lengths:
            raise FormatError(f"{lengths_file}: no path length for question_id {record.question_id}")
        episodes.append(
            AEQAEpisode(
                question=question,
                scene_id=record.episode_history,
                start_position=_xyz(positions[index]),
                start_yaw=float(yaws[index]),
                reference_path_length_m=float(lengths[record.question_id]),
            )
        )
    return episodes


# -- GOAT-Bench -----------------------------------------------------------------------------


def _scene_files(content_dir: Path) -> dict[str, Path]:
    if not content_dir.is_dir():
        raise FormatError(f"{content_dir}: not a folder of GOAT-Bench scene files")
    files: dict[str, Path] = {}
    for path in sorted(content_dir.iterdir()):
        for suffix in (".json.gz", ".json"):
            if path.is_file() and path.name.endswith(suffix):
                scene = path.name[: -len(suffix)]
                if scene in files:
                    raise FormatError(f"{content_dir}: scene {scene} has two files ({files[scene].name}, {path.name})")
                files[scene] = path
                break
    if not files:
        raise FormatError(f"{content_dir}: no <scene>.json.gz or <scene>.json files")
    return files


def _goal(instance: _GoalInstance) -> GOATGoal:
    states = [view.agent_state for view in instance.view_points]
    return GOATGoal(
        object_id=instance.object_id,
        category=instance.object_category,
        position=_xyz(world_position_from_habitat(instance.position)),
        view_positions=world_position_from_habitat([s.position for s in states]),
        view_yaws=world_yaw_from_habitat_quaternion([s.rotation for s in states]),
        view_ious=np.array([view.iou for view in instance.view_points]),
        description=instance.lang_desc,
    )


def _image_goal(params: _ImageGoal, where: str) -> GOATImageGoal:
    habitat_T_glcam = Pose.from_quaternion(params.position, params.rotation)
    try:
        world_T_cam = world_T_cam_from_habitat(habitat_T_glcam.matrix)
    except FormatError as exc:
        raise FormatError(f"{where}: {exc}") from exc
    return GOATImageGoal(
        world_T_cam=world_T_cam,
        hfov_deg=float(params.hfov),
        width_px=params.image_dimensions[0],
        height_px=params.image_dimensions[1],
        frame_coverage=params.frame_coverage,
        object_coverage=params.object_coverage,
    )


def _scene_episodes(
    path: Path, scene: str, split_index: int | None, max_description_words: int | None
) -> list[GOATEpisode]:
    content = _parse(_GOAT_FILE_ADAPTER, path)
    if split_index is not None and split_index >= len(content.episodes):
        raise ConfigError(f"{path}: split_index {split_index} but the scene has {len(content.episodes)} episodes")
    for key, instances in content.goals.items():
        for instance in instances:
            if not key.endswith(f"_{instance.object_category}"):
                raise FormatError(f"{path}: goals[{key!r}] holds a {instance.object_category!r} instance")
    goals = {key: tuple(_goal(instance) for instance in instances) for key, instances in content.goals.items()}
    chosen = content.episodes if split_index is None else content.episodes[split_index : split_index + 1]
    episodes = []
    for record in chosen:
        where = f"{path}: episode {record.episode_id}"
        scene_path = PurePosixPath(record.scene_id)
        if scene_path.name != f"{scene}.basis.glb":
            raise FormatError(f"{where}: scene_id {record.scene_id} is not scene {scene}")
        subtasks = []
        for task_index, task in enumerate(record.tasks):
            subtask = _subtask(task, f"{where}, task {task_index}", scene_path.name, content, goals)
            if subtask.kind == "description" and max_description_words is not None:
                if len((subtask.description or "").split(" ")) > max_description_words:
                    continue
            subtasks.append(subtask)
        position = world_position_from_habitat(record.start_position)
        episodes.append(
            GOATEpisode(
                scene_id=scene_path.parent.name or scene,
                episode_id=record.episode_id,
                start_position=_xyz(position),
                start_yaw=float(world_yaw_from_habitat_quaternion(record.start_rotation)),
                subtasks=tuple(subtasks),
                scene_path=record.scene_id,
            )
        )
    return episodes


def _subtask(
    task: tuple[str | int | None, ...],
    where: str,
    glb_name: str,
    content: _GOATSceneFile,
    goals: dict[str, tuple[GOATGoal, ...]],
) -> GOATSubtask:
    category, kind = str(task[0]), task[1]
    key = f"{glb_name}_{category}"
    if key not in goals:
        raise FormatError(f"{where}: no goals[{key!r}]")
    if kind == "object":
        children = content.goals[key][0].children_object_categories
        instances = goals[key] + tuple(g for child in children for g in goals.get(f"{glb_name}_{child}", ()))
        return GOATSubtask(kind="object", category=category, goals=instances)
    object_id = str(task[2])
    matches = [i for i, goal in enumerate(goals[key]) if goal.object_id == object_id]
    if len(matches) != 1:
        raise FormatError(f"{where}: goals[{key!r}] has {len(matches)} instances {object_id!r}, expected 1")
    goal = goals[key][matches[0]]
    if kind == "description":
        if not goal.description:
            raise FormatError(f"{where}: description goal {object_id} has no lang_desc")
        return GOATSubtask(
            kind="description", category=category, goals=(goal,), object_id=object_id, description=goal.description
        )
    image_index = int(task[3])  # type: ignore[arg-type]  # an image subtask's 4th entry: its index
    image_goals = content.goals[key][matches[0]].image_goals
    if image_index >= len(image_goals):
        raise FormatError(f"{where}: image goal index {image_index} but {object_id} has {len(image_goals)} image_goals")
    return GOATSubtask(
        kind="image",
        category=category,
        goals=(goal,),
        object_id=object_id,
        image_goal=_image_goal(image_goals[image_index], f"{where}, image_goals[{image_index}]"),
        image_goal_index=image_index,
    )


def load_goat_episodes(
    content_dir: str | Path,
    scenes: Iterable[str] | None = None,
    split_index: int | None = None,
    max_description_words: int | None = GOAT_MAX_DESCRIPTION_WORDS,
) -> list[GOATEpisode]:
    """Load GOAT-Bench episodes from a split's ``content/`` folder (``<scene>.json.gz`` or ``.json``).

    val_unseen has 36 scenes × 10 episodes = 360 episodes and 2,669 subtasks; 3D-Mem's "1/10"
    subset is ``split_index=0`` (its ``--split 1``: the first episode of each scene), 36 episodes
    and 278 subtasks.

    Args:
        content_dir: the folder of per-scene files.
        scenes: scene hashes to load (e.g. ``["4ok3usBNeis"]``); None loads all, sorted by name.
        split_index: None for every episode, else only the episode at this position of each
            scene's list.
        max_description_words: drop description subtasks with longer ``lang_desc`` (the
            official and 3D-Mem rule, 55; none in val_unseen); None keeps all.

    Raises:
        FormatError: a malformed file (named, with the field), an unknown scene, a task whose
            goal is missing, or an image index out of range.
        ConfigError: a negative ``split_index`` or one past a scene's episodes.
    """
    if split_index is not None and (isinstance(split_index, bool) or split_index < 0):
        raise ConfigError(f"split_index must be None or a non-negative integer, got {split_index!r}")
    folder = Path(content_dir)
    files = _scene_files(folder)
    wanted = sorted(files) if scenes is None else list(dict.fromkeys(scenes))
    unknown = [scene for scene in wanted if scene not in files]
    if unknown:
        raise FormatError(f"{folder}: no file for scene(s) {unknown}")
    return [
        episode
        for scene in wanted
        for episode in _scene_episodes(files[scene], scene, split_index, max_description_words)
    ]
