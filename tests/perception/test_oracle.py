"""Oracle detector: detections from the instance-id buffer, 3D-Mem filters and seeded noise."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from obsgraph.core import ConfigError, FormatError, Intrinsics, Observation, Pose, config_from_dict
from obsgraph.perception.base import Detector
from obsgraph.perception.oracle import BACKGROUND_3DMEM, DEFAULT_BACKGROUND, OracleConfig, OracleDetector

FLOOR, WALL, CHAIR, SOFA, CUP = 1, 2, 10, 11, 12
LABELS = {FLOOR: "floor", WALL: "Wall", CHAIR: "chair", SOFA: "sofa", CUP: "cup"}
#: Every filter off except what a test turns on.
PERMISSIVE = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0)


def _instance_image() -> np.ndarray:
    """20x20 ids: wall rows 0-4, floor rows 15-19, chair 4x4 (16 px), sofa 6x8 (48 px), cup 2x2."""
    ids = np.zeros((20, 20), np.int32)
    ids[0:5, :] = WALL
    ids[15:20, :] = FLOOR
    ids[6:10, 2:6] = CHAIR
    ids[6:12, 10:18] = SOFA
    ids[13:15, 8:10] = CUP
    return ids


def _observation(ids: np.ndarray, frame_index: int = 0, depth: np.ndarray | None = None) -> Observation:
    h, w = ids.shape
    return Observation(
        rgb=np.zeros((h, w, 3), np.uint8),
        depth=np.full((h, w), 2.0, np.float32) if depth is None else depth,
        world_T_cam=Pose.identity(),
        intrinsics=Intrinsics(10.0, 10.0, w / 2, h / 2, w, h),
        frame_index=frame_index,
        instance_ids=ids,
    )


def test_background_dropped_and_boxes_and_masks_exact() -> None:
    ids = _instance_image()
    detector = OracleDetector(LABELS, PERMISSIVE)
    assert isinstance(detector, Detector)
    detections = detector.detect(_observation(ids, frame_index=3))
    assert [d.instance_id for d in detections] == [CHAIR, SOFA, CUP]
    assert [d.label for d in detections] == ["chair", "sofa", "cup"]
    assert [d.box_xyxy for d in detections] == [(2, 6, 6, 10), (10, 6, 18, 12), (8, 13, 10, 15)]
    assert [d.area_px for d in detections] == [16, 48, 4]
    for detection in detections:
        assert detection.frame_index == 3
        assert detection.mask.shape == (20, 20)
        np.testing.assert_array_equal(detection.mask, ids == detection.instance_id)
        assert 0.6 <= detection.confidence <= 0.95


def test_background_lists_and_replacement() -> None:
    assert {"wall", "floor", "ceiling", "door frame"} == DEFAULT_BACKGROUND
    assert {"wall", "floor", "ceiling", "carpet", "door", "rug", "bath mat", "door frame"} == BACKGROUND_3DMEM
    detections = OracleDetector(LABELS, PERMISSIVE, background=["Sofa"]).detect(_observation(_instance_image()))
    assert [d.label for d in detections] == ["floor", "wall", "chair", "cup"]
    ids = _instance_image()
    ids[13:15, 8:10] = 13
    labels = {**LABELS, 13: "door"}
    kept = [d.label for d in OracleDetector(labels, PERMISSIVE).detect(_observation(ids))]
    like_3dmem = OracleDetector(labels, PERMISSIVE, background=BACKGROUND_3DMEM)
    kept_3dmem = [d.label for d in like_3dmem.detect(_observation(ids))]
    assert (kept, kept_3dmem) == (["chair", "sofa", "door"], ["chair", "sofa"])


@pytest.mark.parametrize(
    ("min_area_px", "ratio", "kept"),
    [
        (4, 0.0, [CHAIR, SOFA, CUP]),
        (5, 0.0, [CHAIR, SOFA]),
        (17, 0.0, [SOFA]),
        (1, 0.0125, [CHAIR, SOFA]),
        (1, 0.05, [SOFA]),
        (1, 0.125, []),
        (30, 0.05, [SOFA]),
    ],
)
def test_min_mask_area_in_pixels_and_as_ratio(min_area_px: int, ratio: float, kept: list[int]) -> None:
    """Masks of 16 (chair), 48 (sofa) and 4 (cup) px in a 400-px frame; the larger threshold
    applies: ratio 0.0125 -> 5 px, 0.05 -> 20 px, 0.125 -> 50 px."""
    config = OracleConfig(min_mask_area_px=min_area_px, min_mask_area_ratio=ratio)
    assert [d.instance_id for d in OracleDetector(LABELS, config).detect(_observation(_instance_image()))] == kept


def test_default_area_thresholds_are_3dmem() -> None:
    config = OracleConfig()
    assert (config.min_mask_area_px, config.min_mask_area_ratio, config.min_confidence) == (25, 0.001, 0.4)
    assert [d.instance_id for d in OracleDetector(LABELS).detect(_observation(_instance_image()))] == [SOFA]


def test_instance_without_valid_depth_is_dropped() -> None:
    ids = _instance_image()
    depth = np.full(ids.shape, 2.0, np.float32)
    depth[ids == CHAIR] = 0.0
    depth[ids == CUP] = np.nan
    depth[ids == SOFA] = 0.0
    depth[6, 10] = 1.5  # one valid pixel keeps the sofa
    detections = OracleDetector(LABELS, PERMISSIVE).detect(_observation(ids, depth=depth))
    assert [d.instance_id for d in detections] == [SOFA]


def test_disconnected_instance_gives_one_detection_with_the_union_box() -> None:
    ids = np.zeros((10, 10), np.int32)
    ids[1:3, 1:3] = CHAIR
    ids[6:9, 5:8] = CHAIR
    (detection,) = OracleDetector(LABELS, PERMISSIVE).detect(_observation(ids))
    assert detection.box_xyxy == (1, 1, 8, 9)
    assert detection.area_px == 13


def test_miss_rate_one_drops_everything() -> None:
    config = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, miss_rate=1.0)
    assert OracleDetector(LABELS, config).detect(_observation(_instance_image())) == []


def test_miss_rate_half_drops_about_half_and_is_deterministic() -> None:
    config = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, miss_rate=0.5, seed=7)
    ids = _instance_image()

    def run(detector: OracleDetector) -> list[list[int]]:
        return [[d.instance_id for d in detector.detect(_observation(ids, frame))] for frame in range(400)]

    first = run(OracleDetector(LABELS, config))
    kept = sum(len(frame) for frame in first) / (3 * 400)
    assert abs(kept - 0.5) < 0.06  # 4 standard deviations of 1,200 fair coin flips
    assert first == run(OracleDetector(LABELS, config))
    other_seed = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, miss_rate=0.5, seed=8)
    assert first != run(OracleDetector(LABELS, other_seed))


def test_noise_of_an_instance_does_not_depend_on_the_others() -> None:
    config = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, miss_rate=0.5, confusion_rate=0.5)
    detector = OracleDetector(LABELS, config, confusions={"sofa": ["couch"]})
    full, alone = _instance_image(), np.where(_instance_image() == SOFA, SOFA, 0).astype(np.int32)
    for frame in range(50):
        in_full = [(d.label, d.confidence) for d in detector.detect(_observation(full, frame)) if d.instance_id == SOFA]
        in_alone = [(d.label, d.confidence) for d in detector.detect(_observation(alone, frame))]
        assert in_full == in_alone


def test_confusion_swaps_only_within_the_similarity_list() -> None:
    config = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, confusion_rate=1.0)
    detector = OracleDetector(LABELS, config, confusions={"Chair": ["stool", "armchair", "chair"]})
    labels: dict[int, set[str]] = {CHAIR: set(), SOFA: set(), CUP: set()}
    for frame in range(60):
        for detection in detector.detect(_observation(_instance_image(), frame)):
            labels[detection.instance_id].add(detection.label)
    assert labels == {CHAIR: {"stool", "armchair"}, SOFA: {"sofa"}, CUP: {"cup"}}


def test_partial_confusion_rate_keeps_some_true_labels() -> None:
    config = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, confusion_rate=0.3)
    detector = OracleDetector(LABELS, config, confusions={"chair": ["stool"]})
    chair_labels = [
        d.label
        for frame in range(300)
        for d in detector.detect(_observation(_instance_image(), frame))
        if d.instance_id == CHAIR
    ]
    assert abs(chair_labels.count("stool") / 300 - 0.3) < 0.11


def test_confusion_into_background_drops_the_detection() -> None:
    config = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, confusion_rate=1.0)
    detector = OracleDetector(LABELS, config, confusions={"cup": ["door frame"]})
    assert [d.instance_id for d in detector.detect(_observation(_instance_image()))] == [CHAIR, SOFA]


def test_confidence_range_and_min_confidence() -> None:
    fixed = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, confidence_range=(0.7, 0.7))
    assert {d.confidence for d in OracleDetector(LABELS, fixed).detect(_observation(_instance_image()))} == {0.7}
    dropped = OracleConfig(min_mask_area_px=1, min_mask_area_ratio=0.0, confidence_range=(0.1, 0.3), min_confidence=0.4)
    assert OracleDetector(LABELS, dropped).detect(_observation(_instance_image())) == []


def test_no_instance_ids_is_a_format_error() -> None:
    intrinsics = Intrinsics(4.0, 4.0, 2.0, 2.0, 4, 4)
    observation = Observation(np.zeros((4, 4, 3), np.uint8), np.ones((4, 4), np.float32), Pose.identity(), intrinsics)
    with pytest.raises(FormatError, match=r"instance ids.*obsgraph\[perception\]"):
        OracleDetector(LABELS).detect(observation)


def test_unknown_and_negative_instance_ids_are_format_errors() -> None:
    ids = _instance_image()
    ids[0, 0] = 99
    with pytest.raises(FormatError, match="99"):
        OracleDetector(LABELS, PERMISSIVE).detect(_observation(ids))
    ids[0, 0] = -1
    with pytest.raises(FormatError, match="non-negative"):
        OracleDetector(LABELS, PERMISSIVE).detect(_observation(ids))


def test_find_label() -> None:
    detector = OracleDetector(LABELS)
    assert detector.find_label(WALL) == "wall"
    assert detector.find_label(99) is None


@pytest.mark.parametrize(
    "options",
    [
        {"miss_rate": 1.5},
        {"confusion_rate": -0.1},
        {"min_mask_area_px": 0},
        {"min_mask_area_ratio": 1.0},
        {"min_confidence": 2.0},
        {"confidence_range": [0.9, 0.5]},
        {"seed": -1},
        {"colour": 1},
    ],
)
def test_config_is_strict(options: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        config_from_dict(OracleConfig, options)


@settings(max_examples=40, deadline=None)
@given(arrays(np.int32, (12, 9), elements=st.integers(0, 4)))
def test_property_each_visible_id_gives_its_exact_mask_and_tight_box(ids: np.ndarray) -> None:
    labels = {i: f"thing {i}" for i in range(1, 5)}
    detections = OracleDetector(labels, PERMISSIVE).detect(_observation(ids))
    assert [d.instance_id for d in detections] == [i for i in range(1, 5) if (ids == i).any()]
    for detection in detections:
        mask = ids == detection.instance_id
        np.testing.assert_array_equal(detection.mask, mask)
        rows, cols = np.nonzero(mask)
        assert detection.box_xyxy == (cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)
