"""Text-prompted segmentation for view refinement: the region a VLM describes, as a mask.

View refinement (paper §3.3) asks the VLM for a view and a description of its task-relevant
region ("the knobs of the stove"); a :class:`Segmenter` turns that description into a mask of
the view, from which :func:`~obsgraph.exploration.refinement.refinement_target` computes where
to go.

The :class:`~obsgraph.core.segmentation.Segmenter` protocol and its result live in ``core``,
because exploration, which calls a segmenter, may import only ``core`` and ``graph`` (DESIGN §2);
they are re-exported here beside the backends, which keep their heavy imports inside their
constructors.

Two implementations:

* :class:`OracleSegmenter` reads the ground-truth instance-id buffer of the view (the embedded
  simulator, recorded data with instance ids). It resolves the description to a label of an
  instance visible in the image, then returns that instance's mask:

  1. the description is split into lower-case words; a label (possibly several words, e.g.
     ``"table lamp"``) *occurs* where its words appear consecutively, each word also matching
     its plural (``+s``, ``+es``);
  2. among the labels of the instances visible with at least ``min_mask_area_px`` pixels, the
     one occurring earliest wins — English puts the head noun before its modifiers ("the lamp
     next to the bed" is a lamp) — then the longer label ("table lamp" over "table"), then
     the alphabetically first;
  3. among the visible instances with that label, those whose attributes (e.g. a colour) occur
     most often in the description are kept when any occurs, and the largest of them (most
     pixels; ties: the smallest id) is returned with score 1.

  Nothing occurs: the result has no mask (score 0).
* :class:`SamSegmenter` is the model backend (``pip install 'obsgraph[perception]'``). SAM-family
  models segment from points or boxes, not from text, so it is grounded: an open-vocabulary
  detector (ultralytics YOLO-World, its classes set to the description) gives the best box, and
  SAM (ultralytics ``SAM``: SAM, SAM 2, MobileSAM weights) segments that box. Weights are local
  files only; nothing is downloaded. The detector's score is the result's score.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.checks import check_fraction, check_int, check_text, is_integer
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import BackendUnavailable, ConfigError, FormatError
from obsgraph.core.segmentation import SegmentationResult, Segmenter
from obsgraph.core.weights import SAM_WEIGHTS_HINT, WEIGHTS_LOAD_ERRORS, YOLO_WORLD_WEIGHTS_HINT, get_weights_file

__all__ = [
    "OracleSegmenter",
    "OracleSegmenterConfig",
    "SamSegmenter",
    "SamSegmenterConfig",
    "SegmentationResult",
    "Segmenter",
    "description_words",
    "make_oracle_segmenter",
    "make_sam_segmenter",
]

_WORD = re.compile(r"[a-z0-9]+")


def description_words(text: str) -> tuple[str, ...]:
    """The lower-case words (letters and digits) of ``text``.

    >>> description_words("The lamp, next to the BED!")
    ('the', 'lamp', 'next', 'to', 'the', 'bed')
    """
    return tuple(_WORD.findall(text.lower()))


@dataclass(frozen=True, slots=True)
class OracleSegmenterConfig:
    """Settings of :class:`OracleSegmenter`.

    Attributes:
        min_mask_area_px: instances with fewer visible pixels are not candidates.
    """

    min_mask_area_px: int = 10

    def __post_init__(self) -> None:
        check_int("OracleSegmenterConfig", "min_mask_area_px", self.min_mask_area_px, at_least=1)


class OracleSegmenter:
    """A :class:`Segmenter` reading the ground-truth instance-id buffer (rules in the module docstring).

    Args:
        labels: ``instance id -> label`` (lower case, e.g. ``"table lamp"``); ids missing from it
            are never returned.
        attributes: optional ``instance id -> attribute phrases`` (e.g. ``("red",)``) used to
            tell instances of one label apart.
        config: settings (defaults when None).

    >>> ids = np.zeros((4, 6), np.int32); ids[:, :2] = 3; ids[:, 3:] = 5
    >>> oracle = OracleSegmenter({3: "lamp", 5: "bed"}, config=OracleSegmenterConfig(min_mask_area_px=1))
    >>> result = oracle.segment(np.zeros((4, 6, 3), np.uint8), "the lamp next to the bed", instance_ids=ids)
    >>> result.label, result.instance_id, int(result.mask.sum())
    ('lamp', 3, 8)
    """

    def __init__(
        self,
        labels: Mapping[int, str],
        attributes: Mapping[int, Sequence[str]] | None = None,
        config: OracleSegmenterConfig | None = None,
    ) -> None:
        self._config = OracleSegmenterConfig() if config is None else config
        self._label_words: dict[int, tuple[str, ...]] = {}
        self._labels: dict[int, str] = {}
        for instance, label in labels.items():
            words = description_words(label) if isinstance(label, str) else ()
            if not is_integer(instance) or not words:
                raise FormatError(
                    f"labels must map integer instance ids to non-empty labels, got {instance!r}: {label!r}"
                )
            self._labels[int(instance)] = " ".join(words)
            self._label_words[int(instance)] = words
        self._attribute_words: dict[int, tuple[tuple[str, ...], ...]] = {}
        for instance, phrases in (attributes or {}).items():
            if isinstance(phrases, str):
                raise FormatError(f"attributes of instance {instance} must be a sequence of phrases, got {phrases!r}")
            self._attribute_words[int(instance)] = tuple(w for w in (description_words(p) for p in phrases) if w)

    @property
    def config(self) -> OracleSegmenterConfig:
        """The segmenter's settings."""
        return self._config

    def segment(
        self, image_rgb: NDArray[np.uint8], description: str, *, instance_ids: NDArray[np.integer] | None = None
    ) -> SegmentationResult:
        """The mask of the instance ``description`` names (module docstring, steps 1–3).

        Raises:
            FormatError: a malformed image or description, or ``instance_ids`` missing or not
                matching the image.
        """
        image = _check_rgb(image_rgb)
        words = _check_description(description)
        if instance_ids is None:
            raise FormatError("the oracle segmenter reads the instance-id buffer: pass instance_ids")
        ids = np.asarray(instance_ids)
        if ids.shape != image.shape[:2] or not np.issubdtype(ids.dtype, np.integer):
            raise FormatError(
                f"instance_ids must be an integer array of shape {image.shape[:2]}, got {ids.dtype} {ids.shape}"
            )
        present, areas = np.unique(ids[ids > 0], return_counts=True)
        visible = {
            int(i): int(a)
            for i, a in zip(present, areas)
            if a >= self._config.min_mask_area_px and int(i) in self._labels
        }
        best: tuple[int, int, str] | None = None
        for label, label_words in {self._labels[i]: self._label_words[i] for i in visible}.items():
            start = _first_occurrence(words, label_words)
            if start is not None:
                key = (start, -len(label_words), label)
                best = key if best is None or key < best else best
        if best is None:
            return SegmentationResult(mask=None, score=0.0)
        label = best[2]
        candidates = [i for i in visible if self._labels[i] == label]
        matches = {
            i: sum(_first_occurrence(words, phrase) is not None for phrase in self._attribute_words.get(i, ()))
            for i in candidates
        }
        if max(matches.values()) > 0:
            candidates = [i for i in candidates if matches[i] == max(matches.values())]
        chosen = min(candidates, key=lambda i: (-visible[i], i))
        return SegmentationResult(mask=ids == chosen, score=1.0, label=label, instance_id=chosen)


def _first_occurrence(words: tuple[str, ...], phrase: tuple[str, ...]) -> int | None:
    """Index of the first run of ``words`` matching ``phrase`` word by word (plurals too), or None."""
    for start in range(len(words) - len(phrase) + 1):
        if all(w in (p, p + "s", p + "es") for w, p in zip(words[start : start + len(phrase)], phrase)):
            return start
    return None


@dataclass(frozen=True, slots=True)
class SamSegmenterConfig:
    """Settings of :class:`SamSegmenter`.

    Attributes:
        sam_weights_path: local ultralytics SAM-family weights (``sam2.1_b.pt``, ``sam_b.pt``,
            ``mobile_sam.pt``); required.
        detector_weights_path: local ultralytics YOLO-World weights (``yolov8s-worldv2.pt``);
            required. Setting its classes runs its CLIP text encoder, whose weights ultralytics
            keeps in its own cache: have them there beforehand when offline.
        device: torch device of both models (``"cpu"``, ``"cuda:0"``).
        min_box_confidence: detector boxes below this score are ignored, in ``[0, 1]``.
    """

    sam_weights_path: str | None = None
    detector_weights_path: str | None = None
    device: str = "cpu"
    min_box_confidence: float = 0.05

    def __post_init__(self) -> None:
        check_text("SamSegmenterConfig", "device", self.device)
        check_fraction("SamSegmenterConfig", "min_box_confidence", self.min_box_confidence)


class SamSegmenter:
    """A :class:`Segmenter` grounding SAM with YOLO-World boxes (module docstring).

    Args:
        config: weights files, device and box threshold.

    Raises:
        ConfigError: a weights path is missing (the message says which file to download) or
            does not exist, or ultralytics cannot load it.
        BackendUnavailable: ultralytics is not installed (``pip install 'obsgraph[perception]'``).
    """

    def __init__(self, config: SamSegmenterConfig | None = None) -> None:
        self._config = SamSegmenterConfig() if config is None else config
        sam_path = get_weights_file(
            self._config.sam_weights_path, "SamSegmenterConfig.sam_weights_path", SAM_WEIGHTS_HINT
        )
        detector_path = get_weights_file(
            self._config.detector_weights_path, "SamSegmenterConfig.detector_weights_path", YOLO_WORLD_WEIGHTS_HINT
        )
        try:
            from ultralytics import SAM, YOLOWorld
        except ImportError as exc:
            raise BackendUnavailable("SAM segmenter", "perception", str(exc)) from exc
        try:
            self._sam: Any = SAM(str(sam_path))
            self._detector: Any = YOLOWorld(str(detector_path))
        except WEIGHTS_LOAD_ERRORS as exc:
            raise ConfigError(f"ultralytics could not load {sam_path} and {detector_path}: {exc}") from exc
        self._prompt: str | None = None

    @property
    def config(self) -> SamSegmenterConfig:
        """The segmenter's settings."""
        return self._config

    def segment(
        self, image_rgb: NDArray[np.uint8], description: str, *, instance_ids: NDArray[np.integer] | None = None
    ) -> SegmentationResult:
        """The SAM mask of the best YOLO-World box for ``description`` (``instance_ids`` is ignored).

        Raises:
            FormatError: a malformed image or description.
        """
        image = _check_rgb(image_rgb)
        prompt = " ".join(_check_description(description))
        if prompt != self._prompt:
            self._detector.set_classes([prompt])
            self._prompt = prompt
        bgr = np.ascontiguousarray(image[..., ::-1])  # ultralytics reads numpy images as OpenCV BGR
        device, threshold = self._config.device, self._config.min_box_confidence
        boxes = self._detector.predict(bgr, conf=threshold, device=device, verbose=False)[0].boxes
        if boxes is None or len(boxes) == 0:
            return SegmentationResult(mask=None, score=0.0, label=prompt)
        confidences = boxes.conf.cpu().numpy()
        best = int(np.argmax(confidences))
        box = [float(v) for v in boxes.xyxy[best].cpu().numpy()]
        masks = self._sam.predict(bgr, bboxes=[box], device=device, verbose=False)[0].masks
        if masks is None or len(masks) == 0:
            return SegmentationResult(mask=None, score=0.0, label=prompt)
        mask = masks.data[0].cpu().numpy() > 0.5
        if mask.shape != image.shape[:2]:
            resized = Image.fromarray(mask).resize((image.shape[1], image.shape[0]), Image.Resampling.NEAREST)
            mask = np.asarray(resized, dtype=bool)
        return SegmentationResult(mask=mask, score=float(np.clip(confidences[best], 0.0, 1.0)), label=prompt)


def _check_rgb(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    array = np.asarray(image)
    if array.ndim != 3 or array.shape[2] != 3 or array.dtype != np.uint8:
        raise FormatError(f"image_rgb must be a uint8 (H, W, 3) image, got {array.dtype} {array.shape}")
    return array


def _check_description(description: str) -> tuple[str, ...]:
    words = description_words(description) if isinstance(description, str) else ()
    if not words:
        raise FormatError(f"a region description must contain words, got {description!r}")
    return words


def make_oracle_segmenter(
    *, labels: Mapping[int, str], attributes: Mapping[int, Sequence[str]] | None = None, **config: Any
) -> OracleSegmenter:
    """The ``"oracle"`` entry of :data:`~obsgraph.core.registry.SEGMENTERS`: an
    :class:`OracleSegmenter` over ``labels`` (instance id -> label) and optional ``attributes``,
    ``config`` being :class:`OracleSegmenterConfig`'s fields as plain data.

    Raises:
        ConfigError: a bad config value.
        FormatError: malformed labels or attributes.
    """
    return OracleSegmenter(labels, attributes, config_from_dict(OracleSegmenterConfig, config))


def make_sam_segmenter(**config: Any) -> SamSegmenter:
    """The ``"sam"`` entry of :data:`~obsgraph.core.registry.SEGMENTERS`: a :class:`SamSegmenter`,
    ``config`` being :class:`SamSegmenterConfig`'s fields as plain data (the two weights files).

    Raises:
        ConfigError: a weights file is not given or missing, or a bad value.
        BackendUnavailable: ultralytics is not installed (``pip install 'obsgraph[perception]'``).
    """
    return SamSegmenter(config_from_dict(SamSegmenterConfig, config))
