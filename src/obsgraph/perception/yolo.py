"""Open-vocabulary detector: ultralytics YOLO-World boxes, SAM or depth-band masks.

Frames without ground-truth instance ids (recorded RGB-D, OpenEQA histories) need a learned
detector. 3D-Mem (``../shared/reference/3dmem.md`` §1.3) runs YOLO-World over a fixed class
vocabulary and segments each box with SAM; :class:`YoloWorldDetector` does the same with the
ultralytics ``YOLOWorld`` and ``SAM`` classes:

1. YOLO-World predicts boxes for the configured vocabulary at ``image_size_px`` input size;
   boxes scoring at least ``min_confidence`` are kept, best first, at most ``max_detections``.
2. Each kept box gets a full-frame mask:

   * with SAM weights, the SAM mask prompted by the box (resized to the frame with nearest
     neighbour when SAM returns another size), intersected with the box;
   * without them, a **depth-band box mask** (:func:`depth_band_mask`): the box pixels whose
     valid depth lies within ``depth_band_m`` of the median valid depth of the box's central
     region (its middle half in each direction). It is a coarse stand-in for a segmenter: it
     keeps the background seen behind the object (the wall behind a chair) out of the object's
     back-projected point cloud, but keeps whatever else in the box lies at the object's depth.

3. Detections whose mask has fewer than ``min_mask_area_px`` pixels are dropped; the box of a
   detection is the tight box of its final mask.

The post-processing (steps 1 to 3 on plain arrays) is :func:`detections_from_boxes`, usable
without ultralytics.

Offline requirements: weights are local files only, nothing is downloaded. ``weights_path``
names ultralytics YOLO-World weights (``yolov8s-worldv2.pt``) and ``sam_weights_path`` optional
SAM-family weights (``sam2.1_b.pt``, ``sam_b.pt``, ``mobile_sam.pt``), all from
https://github.com/ultralytics/assets/releases. Setting the YOLO-World classes (once, in the
constructor) runs its CLIP ViT-B/32 text encoder: ultralytics needs the OpenAI ``clip`` package
(``pip install git+https://github.com/ultralytics/CLIP.git``) and loads ``ViT-B-32.pt`` from the
``clip`` folder of its weights directory (``weights_dir`` in ``yolo settings``); when offline,
both must be there beforehand. ultralytics is imported when the detector is constructed, never
at module import.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.checks import check_fraction, check_int, check_real, check_text, is_integer
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import BackendUnavailable, ConfigError, FormatError
from obsgraph.core.observation import Detection, Observation
from obsgraph.core.weights import SAM_WEIGHTS_HINT, WEIGHTS_LOAD_ERRORS, YOLO_WORLD_WEIGHTS_HINT, get_weights_file

__all__ = [
    "YoloWorldDetector",
    "YoloWorldDetectorConfig",
    "depth_band_mask",
    "detections_from_boxes",
    "frame_masks",
    "make_yolo_world_detector",
    "pixel_box",
]


#: YOLO-World's largest stride; ultralytics rounds other input sizes up to a multiple of it.
_STRIDE_PX = 32


@dataclass(frozen=True, slots=True)
class YoloWorldDetectorConfig:
    """Settings of :class:`YoloWorldDetector`.

    Attributes:
        weights_path: local ultralytics YOLO-World weights (``yolov8s-worldv2.pt``); required by
            the detector, which says what to download when it is None.
        classes: the vocabulary, lower case, non-empty, without duplicates (e.g.
            ``("chair", "sofa", "table lamp")``); a detection's label is one of them.
        sam_weights_path: optional local ultralytics SAM-family weights (``sam2.1_b.pt``,
            ``sam_b.pt``, ``mobile_sam.pt``); None: depth-band box masks.
        device: torch device of the models (``"cpu"``, ``"cuda:0"``).
        min_confidence: boxes scoring below it are dropped, in ``[0, 1]`` (3D-Mem: 0.1).
        max_detections: at most this many boxes per frame, the best-scoring ones; at least 1.
        min_mask_area_px: detections whose final mask has fewer pixels are dropped; at least 1
            (3D-Mem: 25).
        depth_band_m: half-width in metres of the depth band of a depth-band box mask; positive.
        image_size_px: YOLO-World's input size in pixels (the frame is resized to it); a
            multiple of 32, at least 32 (3D-Mem: ultralytics' default 640).
    """

    weights_path: str | None
    classes: tuple[str, ...]
    sam_weights_path: str | None = None
    device: str = "cpu"
    min_confidence: float = 0.1
    max_detections: int = 50
    min_mask_area_px: int = 25
    depth_band_m: float = 0.3
    image_size_px: int = 640

    def __post_init__(self) -> None:
        for name in ("weights_path", "sam_weights_path"):
            check_text("YoloWorldDetectorConfig", name, getattr(self, name), or_none=True)
        if not isinstance(self.classes, tuple) or not self.classes:
            raise ConfigError(
                f"YoloWorldDetectorConfig.classes must be a non-empty tuple of names, got {self.classes!r}"
            )
        for name in self.classes:
            if not isinstance(name, str) or not name.strip() or name != name.strip().lower():
                raise ConfigError(
                    f"YoloWorldDetectorConfig.classes must be non-empty lower-case names without surrounding "
                    f"spaces, got {name!r}"
                )
        duplicates = sorted({name for name in self.classes if self.classes.count(name) > 1})
        if duplicates:
            raise ConfigError(f"YoloWorldDetectorConfig.classes has duplicates: {duplicates}")
        check_text("YoloWorldDetectorConfig", "device", self.device)
        check_fraction("YoloWorldDetectorConfig", "min_confidence", self.min_confidence)
        for name in ("max_detections", "min_mask_area_px"):
            check_int("YoloWorldDetectorConfig", name, getattr(self, name), at_least=1)
        check_real("YoloWorldDetectorConfig", "depth_band_m", self.depth_band_m, low=0, low_open=True)
        size = self.image_size_px
        if not is_integer(size) or size < _STRIDE_PX or size % _STRIDE_PX:
            raise ConfigError(
                f"YoloWorldDetectorConfig.image_size_px must be a multiple of {_STRIDE_PX}, at least {_STRIDE_PX}, "
                f"got {size!r}"
            )


def pixel_box(box_xyxy: Sequence[float], height: int, width: int) -> tuple[int, int, int, int]:
    """The pixels a continuous box covers, as an integer ``(x0, y0, x1, y1)`` box (exclusive
    upper corner) clipped to a ``width × height`` image; it may be empty (``x1 <= x0``).

    Pixel ``(u, v)`` covers ``[u, u + 1) × [v, v + 1)``: every pixel the box overlaps is in.

    >>> pixel_box((1.2, 0.0, 3.0, 2.5), 4, 4)
    (1, 0, 3, 3)
    >>> pixel_box((-3.0, 2.0, 9.0, 3.9), 4, 4)
    (0, 2, 4, 4)
    """
    values = [float(v) for v in box_xyxy]
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise FormatError(f"a box must be 4 finite numbers (x0, y0, x1, y1), got {tuple(box_xyxy)}")
    x0, y0, x1, y1 = values
    return (
        min(max(math.floor(x0), 0), width),
        min(max(math.floor(y0), 0), height),
        min(max(math.ceil(x1), 0), width),
        min(max(math.ceil(y1), 0), height),
    )


def _check_depth(depth: NDArray[np.floating]) -> NDArray[np.floating]:
    array = np.asarray(depth)
    if array.ndim != 2 or not np.issubdtype(array.dtype, np.floating):
        raise FormatError(f"depth must be a 2-D float array in metres, got {array.dtype} {array.shape}")
    return array


def depth_band_mask(depth: NDArray[np.floating], box_xyxy: Sequence[float], band_m: float) -> NDArray[np.bool_]:
    """The depth-band mask of a box: the object the box is centred on, without what lies behind.

    Inside the box (:func:`pixel_box`), the pixels with a valid depth (finite, > 0) within
    ``band_m`` metres of the median valid depth of the box's central region: the middle half of
    the box in each direction (at least one pixel each way). Empty when the central region has
    no valid depth.

    Args:
        depth: ``(H, W)`` float depth in metres; 0 or NaN = invalid.
        box_xyxy: ``(x0, y0, x1, y1)`` box in pixels.
        band_m: half-width of the kept depth band in metres; positive.

    Returns:
        ``(H, W)`` bool mask, False outside the box.

    >>> depth = np.full((4, 8), 5.0, np.float32); depth[:, 2:6] = 2.0
    >>> depth_band_mask(depth, (0, 0, 8, 4), 0.3).sum(axis=0).tolist()
    [0, 0, 4, 4, 4, 4, 0, 0]
    """
    depth = _check_depth(depth)
    if not band_m > 0.0:
        raise FormatError(f"band_m must be positive, got {band_m}")
    height, width = depth.shape
    x0, y0, x1, y1 = pixel_box(box_xyxy, height, width)
    mask = np.zeros((height, width), dtype=bool)
    if x1 <= x0 or y1 <= y0:
        return mask
    box = depth[y0:y1, x0:x1]
    valid = np.isfinite(box) & (box > 0)
    qx, qy = (x1 - x0) // 4, (y1 - y0) // 4
    central = (slice(qy, box.shape[0] - qy), slice(qx, box.shape[1] - qx))
    centre_depths = box[central][valid[central]]
    if centre_depths.size == 0:
        return mask
    median = float(np.median(centre_depths))
    mask[y0:y1, x0:x1] = valid & (np.abs(box - median) <= band_m)
    return mask


def frame_masks(masks: NDArray[Any], height: int, width: int) -> NDArray[np.bool_]:
    """Segmenter masks as ``(N, height, width)`` bool frame masks.

    Args:
        masks: ``(N, h, w)`` masks, bool or numbers (True where above 0.5), of any size; one of
            another size than the frame is resized to it with nearest neighbour.
        height: frame height in pixels.
        width: frame width in pixels.
    """
    array = np.asarray(masks)
    if array.ndim != 3 or not (array.dtype == np.bool_ or np.issubdtype(array.dtype, np.number)):
        raise FormatError(f"masks must be an (N, h, w) bool or numeric array, got {array.dtype} {array.shape}")
    binary = array > 0.5
    if binary.shape[1:] == (height, width):
        return binary
    if 0 in binary.shape[1:]:
        raise FormatError(f"masks must not be empty images, got shape {array.shape}")
    resized = np.zeros((len(binary), height, width), dtype=bool)
    for k, mask in enumerate(binary):
        resized[k] = np.asarray(Image.fromarray(mask).resize((width, height), Image.Resampling.NEAREST), dtype=bool)
    return resized


def detections_from_boxes(
    boxes_xyxy: NDArray[np.floating],
    scores: NDArray[np.floating],
    class_ids: NDArray[np.number],
    depth: NDArray[np.floating],
    config: YoloWorldDetectorConfig,
    frame_index: int = 0,
    masks: NDArray[Any] | None = None,
) -> list[Detection]:
    """Detections from detector boxes (steps 1 to 3 of the module docstring).

    Boxes scoring below ``config.min_confidence`` are dropped, the others ordered best first
    (ties: input order) and cut to ``config.max_detections``; each then gets its mask — the
    segmenter mask intersected with the box, or without ``masks`` the depth-band mask of the box
    — and is dropped when the mask has fewer than ``config.min_mask_area_px`` pixels.

    Args:
        boxes_xyxy: ``(N, 4)`` boxes ``(x0, y0, x1, y1)`` in frame pixels.
        scores: ``(N,)`` detector scores; a detection's confidence is its score clipped to [0, 1].
        class_ids: ``(N,)`` integral indices into ``config.classes``.
        depth: ``(H, W)`` float depth in metres of the frame; 0 or NaN = invalid.
        config: vocabulary and thresholds.
        frame_index: the frame's :attr:`Observation.frame_index`.
        masks: optional ``(N, h, w)`` segmenter masks of the boxes, in the boxes' order
            (:func:`frame_masks` brings them to the frame size).

    Returns:
        Detections best first, each with an ``(H, W)`` mask, the tight box of the mask and no
        instance id.

    Raises:
        FormatError: arrays of inconsistent shapes, non-finite values, or a class index outside
            the vocabulary.
    """
    depth = _check_depth(depth)
    height, width = depth.shape
    boxes = np.asarray(boxes_xyxy, dtype=np.float64)
    score = np.asarray(scores, dtype=np.float64)
    cls = np.asarray(class_ids, dtype=np.float64)
    count = len(score)
    if boxes.shape != (count, 4) or score.shape != (count,) or cls.shape != (count,):
        raise FormatError(
            f"expected (N, 4) boxes, (N,) scores and (N,) class ids, got {boxes.shape}, {score.shape}, {cls.shape}"
        )
    if not (np.isfinite(boxes).all() and np.isfinite(score).all()):
        raise FormatError("boxes and scores must be finite")
    if not (np.all(cls == np.round(cls)) and np.all((cls >= 0) & (cls < len(config.classes)))):
        raise FormatError(f"class ids must be integers in [0, {len(config.classes)}), got {cls.tolist()}")
    segmented = None
    if masks is not None:
        segmented = frame_masks(masks, height, width)
        if len(segmented) != count:
            raise FormatError(f"got {len(segmented)} masks for {count} boxes")
    kept = [i for i in np.argsort(-score, kind="stable").tolist() if score[i] >= config.min_confidence]
    detections = []
    for i in kept[: config.max_detections]:
        if segmented is None:
            mask = depth_band_mask(depth, boxes[i], config.depth_band_m)
        else:
            x0, y0, x1, y1 = pixel_box(boxes[i], height, width)
            mask = np.zeros((height, width), dtype=bool)
            mask[y0:y1, x0:x1] = segmented[i, y0:y1, x0:x1]
        if int(mask.sum()) < config.min_mask_area_px:
            continue
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        detections.append(
            Detection(
                frame_index=frame_index,
                mask=mask,
                box_xyxy=(int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1),
                label=config.classes[int(cls[i])],
                confidence=float(np.clip(score[i], 0.0, 1.0)),
            )
        )
    return detections


class YoloWorldDetector:
    """A :class:`~obsgraph.perception.base.Detector` backed by ultralytics YOLO-World (and SAM).

    Args:
        config: weights files, vocabulary, device and thresholds.

    Raises:
        ConfigError: a weights path is not set (the message says which file to download) or does
            not exist, ultralytics cannot load a weights file, or the CLIP text encoder cannot
            set the vocabulary (its weights are not in ultralytics' cache when offline).
        BackendUnavailable: ultralytics, or the ``clip`` package its text encoder needs, is not
            installed (``pip install 'obsgraph[perception]'``).
    """

    def __init__(self, config: YoloWorldDetectorConfig) -> None:
        self._config = config
        weights = get_weights_file(config.weights_path, "YoloWorldDetectorConfig.weights_path", YOLO_WORLD_WEIGHTS_HINT)
        sam_weights = (
            None
            if config.sam_weights_path is None
            else get_weights_file(config.sam_weights_path, "YoloWorldDetectorConfig.sam_weights_path", SAM_WEIGHTS_HINT)
        )
        try:
            from ultralytics import SAM, YOLOWorld
        except ImportError as exc:
            raise BackendUnavailable("YOLO-World detector", "perception", str(exc)) from exc
        try:
            self._model: Any = YOLOWorld(str(weights))
        except WEIGHTS_LOAD_ERRORS as exc:
            raise ConfigError(f"ultralytics could not load the YOLO-World weights {weights}: {exc}") from exc
        self._sam: Any = None
        if sam_weights is not None:
            try:
                self._sam = SAM(str(sam_weights))
            except WEIGHTS_LOAD_ERRORS as exc:
                raise ConfigError(f"ultralytics could not load the SAM weights {sam_weights}: {exc}") from exc
        try:
            self._model.set_classes(list(config.classes))
        except ImportError as exc:
            raise BackendUnavailable(
                "YOLO-World's CLIP text encoder",
                "perception",
                str(exc),
                install="pip install 'obsgraph[perception]' and the clip package: "
                "pip install git+https://github.com/ultralytics/CLIP.git",
            ) from exc
        except (OSError, RuntimeError) as exc:
            raise ConfigError(
                "YOLO-World could not encode its classes with CLIP ViT-B/32; offline, ViT-B-32.pt must already be "
                f"in the clip folder of ultralytics' weights_dir (see yolo settings): {exc}"
            ) from exc

    @property
    def config(self) -> YoloWorldDetectorConfig:
        """The detector's settings."""
        return self._config

    def detect(self, observation: Observation) -> list[Detection]:
        """The detections of ``observation``, best first (module docstring; no instance ids).

        Raises:
            FormatError: the models returned malformed predictions.
        """
        config = self._config
        bgr = np.ascontiguousarray(observation.rgb[..., ::-1])  # ultralytics reads numpy images as OpenCV BGR
        boxes = self._model.predict(
            bgr,
            conf=config.min_confidence,
            imgsz=config.image_size_px,
            max_det=config.max_detections,
            device=config.device,
            verbose=False,
        )[0].boxes
        xyxy = boxes.xyxy.cpu().numpy()
        scores = boxes.conf.cpu().numpy()
        class_ids = boxes.cls.cpu().numpy()
        masks = None
        if self._sam is not None and len(xyxy):
            prompts = [[float(v) for v in box] for box in xyxy]
            result = self._sam.predict(bgr, bboxes=prompts, device=config.device, verbose=False)[0].masks
            height, width = observation.depth.shape
            masks = np.zeros((0, height, width), dtype=bool) if result is None else result.data.cpu().numpy()
        return detections_from_boxes(
            xyxy, scores, class_ids, observation.depth, config, frame_index=observation.frame_index, masks=masks
        )


def make_yolo_world_detector(
    *, classes: Sequence[str], weights_path: str | None = None, sam_weights_path: str | None = None, **config: Any
) -> YoloWorldDetector:
    """The ``"yolo-world"`` entry of :data:`~obsgraph.core.registry.DETECTORS`: a
    :class:`YoloWorldDetector` over the vocabulary ``classes``, with local ``weights_path`` (and
    optionally ``sam_weights_path``), ``config`` being the other fields of
    :class:`YoloWorldDetectorConfig` as plain data.

    Raises:
        ConfigError: a bad setting, or missing weights (the message says which file to download).
        BackendUnavailable: ultralytics is not installed (``pip install 'obsgraph[perception]'``).
    """
    settings = {"weights_path": weights_path, "classes": list(classes), "sam_weights_path": sam_weights_path, **config}
    return YoloWorldDetector(config_from_dict(YoloWorldDetectorConfig, settings))
