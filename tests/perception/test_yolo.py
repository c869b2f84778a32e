"""YOLO-World detector: config checks, depth-band masks, box post-processing, and the ultralytics
calls (through a fake ultralytics module; the real package only for rejecting garbage weights)."""

from __future__ import annotations

import pickle
import sys
import types
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from obsgraph.core import (
    BackendUnavailable,
    ConfigError,
    FormatError,
    Intrinsics,
    Observation,
    Pose,
)
from obsgraph.perception.base import Detector
from obsgraph.perception.yolo import (
    YoloWorldDetector,
    YoloWorldDetectorConfig,
    depth_band_mask,
    detections_from_boxes,
    frame_masks,
    pixel_box,
)

CLASSES = ("chair", "sofa", "cup")
CHAIR, SOFA, CUP = 0, 1, 2
#: A config for the post-processing tests (no weights needed there).
BASE = YoloWorldDetectorConfig(weights_path=None, classes=CLASSES, min_mask_area_px=10)


def _scene() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """20x30 depth: a wall at 5 m, a chair at 2 m (rows 2-7, cols 2-9, 48 px), a sofa at 3 m
    (rows 10-17, cols 12-27, 128 px) and a cup at 1 m (rows 14-16, cols 3-5, 9 px)."""
    depth = np.full((20, 30), 5.0, np.float32)
    objects = {name: np.zeros((20, 30), bool) for name in ("chair", "sofa", "cup")}
    objects["chair"][2:8, 2:10] = True
    objects["sofa"][10:18, 12:28] = True
    objects["cup"][14:17, 3:6] = True
    for name, metres in (("chair", 2.0), ("sofa", 3.0), ("cup", 1.0)):
        depth[objects[name]] = metres
    return depth, objects


#: Loose boxes around the chair, the sofa and the cup of :func:`_scene` (each also covers wall).
BOXES = np.array([[1.0, 1.0, 11.0, 9.0], [11.0, 9.0, 29.0, 19.0], [2.0, 13.0, 7.0, 18.0]])
IDS = np.array([CHAIR, SOFA, CUP], dtype=np.float32)


# ----------------------------------------------------------------------------- config


def test_config_defaults() -> None:
    config = YoloWorldDetectorConfig(weights_path="w.pt", classes=("chair",))
    assert (config.sam_weights_path, config.device) == (None, "cpu")
    assert (config.min_confidence, config.max_detections) == (0.1, 50)
    assert (config.min_mask_area_px, config.depth_band_m, config.image_size_px) == (25, 0.3, 640)


@pytest.mark.parametrize(
    "field, value",
    [
        ("weights_path", ""),
        ("weights_path", 3),
        ("sam_weights_path", ""),
        ("classes", ()),
        ("classes", ["chair"]),
        ("classes", "chair"),
        ("classes", ("Chair",)),
        ("classes", ("",)),
        ("classes", (" chair",)),
        ("classes", ("chair", "sofa", "chair")),
        ("classes", ("chair", 3)),
        ("device", ""),
        ("device", None),
        ("min_confidence", -0.1),
        ("min_confidence", 1.5),
        ("min_confidence", float("nan")),
        ("min_confidence", True),
        ("max_detections", 0),
        ("max_detections", 2.0),
        ("max_detections", True),
        ("min_mask_area_px", 0),
        ("min_mask_area_px", 1.5),
        ("depth_band_m", 0.0),
        ("depth_band_m", -0.3),
        ("depth_band_m", float("inf")),
        ("depth_band_m", float("nan")),
        ("image_size_px", 16),
        ("image_size_px", 100),
        ("image_size_px", 640.0),
    ],
)
def test_config_refuses_bad_values(field: str, value: Any) -> None:
    with pytest.raises(ConfigError, match=field):
        replace(YoloWorldDetectorConfig(weights_path="w.pt", classes=("chair", "sofa")), **{field: value})


# ----------------------------------------------------------------------------- depth-band mask


def test_pixel_box_covers_every_overlapped_pixel_and_clips() -> None:
    assert pixel_box((2.5, 2.2, 13.1, 10.9), 20, 30) == (2, 2, 14, 11)
    assert pixel_box((-4.0, -1.0, 40.0, 25.0), 20, 30) == (0, 0, 30, 20)
    with pytest.raises(FormatError):
        pixel_box((0.0, 0.0, float("nan"), 3.0), 20, 30)


def test_depth_band_mask_keeps_the_object_not_the_wall_behind_it() -> None:
    depth = np.full((12, 16), 5.0, np.float32)
    depth[3:9, 4:12] = 2.0  # the object, 6x8, inside the box
    depth[0:5, 14:16] = 2.0  # something else at 2 m, outside the box
    depth[5, 6] = 0.0  # invalid depth on the object
    depth[6, 7] = np.nan
    expected = np.zeros((12, 16), bool)
    expected[3:9, 4:12] = True
    expected[5, 6] = expected[6, 7] = False
    mask = depth_band_mask(depth, (2.5, 2.2, 13.1, 10.9), 0.3)  # pixel box (2, 2, 14, 11)
    np.testing.assert_array_equal(mask, expected)
    assert mask.sum() == 46


def test_depth_band_mask_band_is_around_the_central_median() -> None:
    depth = np.full((8, 8), 5.0, np.float32)
    depth[2:6, 2:6] = 2.0  # the central region of the box (0, 0, 8, 8) is exactly this
    depth[0, :] = 2.25  # within 0.3 m of the median: kept (the coarse part of the mask)
    depth[7, :] = 2.4  # 0.4 m away: dropped
    mask = depth_band_mask(depth, (0, 0, 8, 8), 0.3)
    assert mask[0].all() and not mask[7].any()
    assert mask.sum() == 16 + 8
    assert depth_band_mask(depth, (0, 0, 8, 8), 0.5).sum() == 16 + 16


def test_depth_band_mask_is_empty_without_valid_depth() -> None:
    depth = np.full((8, 8), 3.0, np.float32)
    depth[0:4, 0:4] = 0.0
    depth[4:8, 4:8] = np.nan
    assert not depth_band_mask(depth, (0, 0, 4, 4), 0.3).any()
    assert not depth_band_mask(depth, (4, 4, 8, 8), 0.3).any()
    assert not depth_band_mask(depth, (5, 5, 5, 8), 0.3).any()  # empty box
    hollow = np.zeros((8, 8), np.float32)
    hollow[0, :] = 3.0  # valid depth only outside the box's central region (rows 2-5)
    assert not depth_band_mask(hollow, (0, 0, 8, 8), 0.3).any()
    near = np.full((8, 8), 0.2, np.float32)  # an object 0.2 m away: 0 m is within its band but invalid
    near[0, :3] = 0.0
    assert depth_band_mask(near, (0, 0, 8, 8), 0.3).sum() == 64 - 3
    with pytest.raises(FormatError):
        depth_band_mask(np.zeros((8, 8, 1), np.float32), (0, 0, 4, 4), 0.3)


# ----------------------------------------------------------------------------- post-processing


def test_boxes_become_detections_best_first_with_tight_boxes() -> None:
    depth, objects = _scene()
    scores = np.array([0.5, 0.9, 0.7], np.float32)
    detections = detections_from_boxes(BOXES, scores, IDS, depth, BASE, frame_index=7)
    assert [d.label for d in detections] == ["sofa", "chair"]  # the 9 px cup is below 10 px
    assert [d.box_xyxy for d in detections] == [(12, 10, 28, 18), (2, 2, 10, 8)]
    assert [d.confidence for d in detections] == pytest.approx([0.9, 0.5])
    assert [d.area_px for d in detections] == [128, 48]
    np.testing.assert_array_equal(detections[0].mask, objects["sofa"])
    np.testing.assert_array_equal(detections[1].mask, objects["chair"])
    assert all(d.frame_index == 7 and d.instance_id is None for d in detections)
    with_cup = detections_from_boxes(BOXES, scores, IDS, depth, replace(BASE, min_mask_area_px=9))
    assert [d.label for d in with_cup] == ["sofa", "cup", "chair"]
    assert with_cup[1].box_xyxy == (3, 14, 6, 17)


def test_thresholds_ties_and_clipped_confidences() -> None:
    depth, _ = _scene()
    scores = np.array([0.5, 0.9, 0.7])
    cheap = replace(BASE, min_mask_area_px=1)
    assert [d.label for d in detections_from_boxes(BOXES, scores, IDS, depth, replace(cheap, min_confidence=0.6))] == [
        "sofa",
        "cup",
    ]
    assert [d.label for d in detections_from_boxes(BOXES, scores, IDS, depth, replace(cheap, max_detections=1))] == [
        "sofa"
    ]
    # the cap keeps the best boxes before the area filter: sofa and cup, and the cup is too small
    assert [d.label for d in detections_from_boxes(BOXES, scores, IDS, depth, replace(BASE, max_detections=2))] == [
        "sofa"
    ]
    tied = detections_from_boxes(BOXES, np.array([1.3, 0.4, 1.3]), IDS, depth, cheap)
    assert [(d.label, d.confidence) for d in tied] == [("chair", 1.0), ("cup", 1.0), ("sofa", 0.4)]
    assert detections_from_boxes(np.zeros((0, 4)), np.zeros(0), np.zeros(0), depth, BASE) == []


def test_bad_predictions_are_refused() -> None:
    depth, _ = _scene()
    scores = np.array([0.5, 0.9, 0.7])
    with pytest.raises(FormatError, match="class ids"):
        detections_from_boxes(BOXES, scores, np.array([0, 1, 3]), depth, BASE)
    with pytest.raises(FormatError, match="class ids"):
        detections_from_boxes(BOXES, scores, np.array([0, 1, 0.5]), depth, BASE)
    with pytest.raises(FormatError, match=r"\(N, 4\)"):
        detections_from_boxes(BOXES[:2], scores, IDS, depth, BASE)
    with pytest.raises(FormatError, match="finite"):
        detections_from_boxes(BOXES, np.array([0.5, np.nan, 0.7]), IDS, depth, BASE)
    with pytest.raises(FormatError, match="2 masks for 3 boxes"):
        detections_from_boxes(BOXES, scores, IDS, depth, BASE, masks=np.ones((2, 20, 30), bool))


def test_segmenter_masks_are_cut_to_their_box_and_ignore_depth() -> None:
    depth, _ = _scene()
    masks = np.zeros((2, 20, 30), bool)
    masks[0, :, 5:15] = True  # spills out of the chair's box (1, 1, 11, 9) on every side but the left
    masks[1, 9:19, 11:29] = True  # the whole sofa box, wall included
    detections = detections_from_boxes(BOXES[:2], np.array([0.8, 0.6]), IDS[:2], depth, BASE, masks=masks)
    assert [d.label for d in detections] == ["chair", "sofa"]
    assert detections[0].box_xyxy == (5, 1, 11, 9)
    assert detections[0].area_px == 6 * 8
    assert detections[1].box_xyxy == (11, 9, 29, 19)
    assert detections[1].area_px == 18 * 10


def test_frame_masks_threshold_and_nearest_resize() -> None:
    half = np.zeros((1, 10, 15), np.float32)
    half[0, 1:4, 1:5] = 0.9
    half[0, 6, 6] = 0.4  # below 0.5: not in the mask
    full = frame_masks(half, 20, 30)
    expected = np.zeros((1, 20, 30), bool)
    expected[0, 2:8, 2:10] = True
    np.testing.assert_array_equal(full, expected)
    assert frame_masks(np.zeros((0, 10, 15), bool), 20, 30).shape == (0, 20, 30)
    with pytest.raises(FormatError):
        frame_masks(np.zeros((20, 30), bool), 20, 30)


# ----------------------------------------------------------------------------- the detector


class _Tensor:
    """The part of a torch tensor the detector uses."""

    def __init__(self, array: Any) -> None:
        self.array = np.asarray(array)

    def cpu(self) -> _Tensor:
        return self

    def numpy(self) -> np.ndarray:
        return self.array


class _FakeUltralytics:
    """A fake ``ultralytics`` package whose models record their calls and return set predictions."""

    def __init__(self, boxes: np.ndarray, scores: np.ndarray, class_ids: np.ndarray, masks: np.ndarray | None = None):
        self.calls: list[tuple[str, Any]] = []
        fake = self

        class YOLOWorld:
            def __init__(self, path: str) -> None:
                fake.calls.append(("YOLOWorld", path))

            def set_classes(self, classes: list[str]) -> None:
                fake.calls.append(("set_classes", list(classes)))

            def predict(self, image: np.ndarray, **kwargs: Any) -> list[SimpleNamespace]:
                fake.calls.append(("predict", (image.copy(), kwargs)))
                return [
                    SimpleNamespace(
                        boxes=SimpleNamespace(xyxy=_Tensor(boxes), conf=_Tensor(scores), cls=_Tensor(class_ids))
                    )
                ]

        class SAM:
            def __init__(self, path: str) -> None:
                fake.calls.append(("SAM", path))

            def predict(self, image: np.ndarray, bboxes: list[list[float]], **kwargs: Any) -> list[SimpleNamespace]:
                fake.calls.append(("sam_predict", (image.copy(), bboxes, kwargs)))
                return [SimpleNamespace(masks=SimpleNamespace(data=_Tensor(masks)))]

        self.module = types.ModuleType("ultralytics")
        self.module.YOLOWorld = YOLOWorld  # type: ignore[attr-defined]
        self.module.SAM = SAM  # type: ignore[attr-defined]

    def named(self, name: str) -> list[Any]:
        return [args for call, args in self.calls if call == name]


def _observation(depth: np.ndarray, frame_index: int = 4) -> Observation:
    h, w = depth.shape
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 10, 20, 30
    return Observation(
        rgb=rgb,
        depth=depth,
        world_T_cam=Pose.identity(),
        intrinsics=Intrinsics(20.0, 20.0, w / 2, h / 2, w, h),
        frame_index=frame_index,
    )


def _weights(tmp_path: Path, name: str) -> str:
    path = tmp_path / name
    path.write_bytes(b"not really weights")
    return str(path)


def test_detector_needs_weights_then_the_package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ConfigError, match="yolov8s-worldv2.pt"):
        YoloWorldDetector(YoloWorldDetectorConfig(weights_path=None, classes=CLASSES))
    with pytest.raises(ConfigError, match="no weights file"):
        YoloWorldDetector(YoloWorldDetectorConfig(weights_path=str(tmp_path / "missing.pt"), classes=CLASSES))
    weights = _weights(tmp_path, "yolov8s-worldv2.pt")
    with pytest.raises(ConfigError, match="sam_weights_path: no weights file"):
        YoloWorldDetector(YoloWorldDetectorConfig(weights, CLASSES, sam_weights_path=str(tmp_path / "sam_b.pt")))
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # as if not installed
    with pytest.raises(BackendUnavailable, match=r"obsgraph\[perception\]"):
        YoloWorldDetector(YoloWorldDetectorConfig(weights, CLASSES))


def test_detect_with_depth_band_masks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    depth, objects = _scene()
    fake = _FakeUltralytics(BOXES, np.array([0.5, 0.9, 0.7], np.float32), IDS)
    monkeypatch.setitem(sys.modules, "ultralytics", fake.module)
    weights = _weights(tmp_path, "yolov8s-worldv2.pt")
    config = YoloWorldDetectorConfig(
        weights, CLASSES, min_confidence=0.2, max_detections=7, min_mask_area_px=10, image_size_px=320
    )
    detector = YoloWorldDetector(config)
    assert isinstance(detector, Detector)
    assert detector.config is config
    first = detector.detect(_observation(depth, frame_index=4))
    second = detector.detect(_observation(depth, frame_index=5))
    assert fake.named("YOLOWorld") == [weights]
    assert fake.named("set_classes") == [["chair", "sofa", "cup"]]  # once, in the constructor
    assert fake.named("SAM") == []
    image, kwargs = fake.named("predict")[0]
    assert image.shape == (20, 30, 3) and image.flags.c_contiguous
    assert image[0, 0].tolist() == [30, 20, 10]  # BGR
    assert kwargs == {"conf": 0.2, "imgsz": 320, "max_det": 7, "device": "cpu", "verbose": False}
    assert [(d.label, d.box_xyxy, d.frame_index) for d in first] == [
        ("sofa", (12, 10, 28, 18), 4),
        ("chair", (2, 2, 10, 8), 4),
    ]
    np.testing.assert_array_equal(first[1].mask, objects["chair"])
    assert [d.frame_index for d in second] == [5, 5]


def test_detect_with_sam_masks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    depth, _ = _scene()
    half = np.zeros((2, 10, 15), np.float32)  # SAM masks at half the frame size
    half[0, :, 2:6] = 1.0  # frame cols 4-11, all rows: cut to the chair box (1, 1, 11, 9)
    half[1, 5:9, 6:14] = 1.0  # frame rows 10-17, cols 12-27: the sofa
    boxes = BOXES[:2] + 0.4  # fractional boxes: pixel boxes (1, 1, 12, 10) and (11, 9, 30, 20)
    fake = _FakeUltralytics(boxes, np.array([0.8, 0.6], np.float32), IDS[:2], masks=half)
    monkeypatch.setitem(sys.modules, "ultralytics", fake.module)
    weights, sam = _weights(tmp_path, "yolov8s-worldv2.pt"), _weights(tmp_path, "mobile_sam.pt")
    detector = YoloWorldDetector(YoloWorldDetectorConfig(weights, CLASSES, sam_weights_path=sam, device="cuda:0"))
    detections = detector.detect(_observation(depth))
    assert fake.named("SAM") == [sam]
    image, bboxes, kwargs = fake.named("sam_predict")[0]
    assert image[0, 0].tolist() == [30, 20, 10]  # BGR
    assert bboxes == boxes.tolist() and all(type(v) is float for box in bboxes for v in box)  # plain floats
    assert kwargs == {"device": "cuda:0", "verbose": False}
    assert [(d.label, d.box_xyxy, d.area_px) for d in detections] == [
        ("chair", (4, 1, 12, 10), 8 * 9),
        ("sofa", (12, 10, 28, 18), 128),
    ]
    assert detections[0].confidence == pytest.approx(0.8)


def test_detect_without_boxes_skips_sam(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    depth, _ = _scene()
    fake = _FakeUltralytics(np.zeros((0, 4), np.float32), np.zeros(0, np.float32), np.zeros(0, np.float32))
    monkeypatch.setitem(sys.modules, "ultralytics", fake.module)
    config = YoloWorldDetectorConfig(_weights(tmp_path, "w.pt"), CLASSES, sam_weights_path=_weights(tmp_path, "s.pt"))
    assert YoloWorldDetector(config).detect(_observation(depth)) == []
    assert fake.named("sam_predict") == []


def test_loading_and_text_encoder_failures(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = _FakeUltralytics(np.zeros((0, 4)), np.zeros(0), np.zeros(0))
    monkeypatch.setitem(sys.modules, "ultralytics", fake.module)
    config = YoloWorldDetectorConfig(_weights(tmp_path, "yolov8s-worldv2.pt"), CLASSES)

    def garbage(self: Any, path: str) -> None:
        raise pickle.UnpicklingError("invalid load key, 'n'.")

    def no_clip(self: Any, classes: list[str]) -> None:
        raise ModuleNotFoundError("No module named 'clip'")

    def offline(self: Any, classes: list[str]) -> None:
        raise ConnectionError("Download failure for ViT-B-32.pt")

    with monkeypatch.context() as patch:
        patch.setattr(fake.module.YOLOWorld, "__init__", garbage)
        with pytest.raises(ConfigError, match="could not load the YOLO-World weights"):
            YoloWorldDetector(config)
    with monkeypatch.context() as patch:
        patch.setattr(fake.module.SAM, "__init__", garbage)
        with pytest.raises(ConfigError, match="could not load the SAM weights"):
            YoloWorldDetector(replace(config, sam_weights_path=_weights(tmp_path, "sam_b.pt")))
    with monkeypatch.context() as patch:
        patch.setattr(fake.module.YOLOWorld, "set_classes", no_clip)
        with pytest.raises(BackendUnavailable, match="ultralytics/CLIP"):
            YoloWorldDetector(config)
    with monkeypatch.context() as patch:
        patch.setattr(fake.module.YOLOWorld, "set_classes", offline)
        with pytest.raises(ConfigError, match="ViT-B-32.pt"):
            YoloWorldDetector(config)


def test_real_ultralytics_rejects_garbage_weights(tmp_path: Path) -> None:
    pytest.importorskip("ultralytics")
    with pytest.raises(ConfigError, match="could not load"):
        YoloWorldDetector(YoloWorldDetectorConfig(_weights(tmp_path, "yolov8s-worldv2.pt"), CLASSES))
