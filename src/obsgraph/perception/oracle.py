"""Oracle perception: detections read from the ground-truth instance-id buffer of a frame.

The oracle stands in for 3D-Mem's YOLO-World + SAM pipeline (``../shared/reference/3dmem.md``
§1.3) wherever a simulator or dataset gives instance ids. It gives **one detection per visible
instance id** — the whole visible region of the instance, even when an occluder splits it into
several parts, as a box-prompted segmenter would return one mask per instance. It then applies
3D-Mem's filters and optional, seeded detector noise.

Per frame, for every instance id ``> 0`` in the buffer, in increasing id order:

1. drop it when its mask has fewer than ``max(min_mask_area_px, min_mask_area_ratio · H · W)``
   pixels, or when none of its pixels has a valid depth (nothing to back-project);
2. miss it with probability ``miss_rate``;
3. with probability ``confusion_rate``, swap its label for one of its similar categories
   (``confusions[label]``, chosen uniformly), when it has any;
4. drop it when the (possibly swapped) label is a background category (``DEFAULT_BACKGROUND``:
   wall, floor, ceiling, door frame; ``BACKGROUND_3DMEM`` adds 3D-Mem's door, rug, carpet, bath mat);
5. draw its confidence uniformly in ``confidence_range`` and drop it below ``min_confidence``.

The random draws of one instance in one frame come from a generator seeded with
``(seed, frame_index, instance_id)``, so a frame re-run gives the same detections and the noise
of one instance does not depend on which other instances are visible.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from obsgraph.core.checks import check_fraction, check_int
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.observation import Detection, Observation

__all__ = ["BACKGROUND_3DMEM", "DEFAULT_BACKGROUND", "OracleConfig", "OracleDetector", "make_oracle_detector"]

#: Categories dropped as background by default: the structure of a building (the embedded
#: simulator's background kinds), which 3D-Mem drops too.
DEFAULT_BACKGROUND: frozenset[str] = frozenset({"wall", "floor", "ceiling", "door frame"})

#: 3D-Mem's exact background list (3dmem.md §1.3, ``filter_detections``) plus ``door frame``. It
#: also drops doors, rugs, carpets and bath mats, so questions about them (an open door) lose
#: their evidence; pass it as ``background`` to reproduce 3D-Mem's filter.
BACKGROUND_3DMEM: frozenset[str] = DEFAULT_BACKGROUND | {"carpet", "door", "rug", "bath mat"}


@dataclass(frozen=True, slots=True)
class OracleConfig:
    """Filters and noise of :class:`OracleDetector` (defaults: 3D-Mem's thresholds, no noise).

    Attributes:
        seed: base seed of the per-(frame, instance) noise; non-negative.
        miss_rate: probability that a visible instance is not detected, in ``[0, 1]``.
        confusion_rate: probability that a detection takes a similar category's label, in
            ``[0, 1]``.
        min_mask_area_px: smallest mask kept, in pixels (3D-Mem ``mask_area_threshold`` 25).
        min_mask_area_ratio: smallest mask kept, as a fraction of ``H · W`` (3D-Mem
            ``min_mask_size_ratio`` 0.001, i.e. 1,638 px at its 1280², 130 px at 360²); this is
            the resolution-independent threshold, the larger of the two applies.
        confidence_range: ``(low, high)`` of the uniform confidence of a detection.
        min_confidence: detections below it are dropped (3D-Mem
            ``object_detection_confidence_threshold`` 0.4).
    """

    seed: int = 0
    miss_rate: float = 0.0
    confusion_rate: float = 0.0
    min_mask_area_px: int = 25
    min_mask_area_ratio: float = 0.001
    confidence_range: tuple[float, float] = (0.6, 0.95)
    min_confidence: float = 0.4

    def __post_init__(self) -> None:
        check_int("OracleConfig", "seed", self.seed, at_least=0)
        for name in ("miss_rate", "confusion_rate", "min_confidence"):
            check_fraction("OracleConfig", name, getattr(self, name))
        check_int("OracleConfig", "min_mask_area_px", self.min_mask_area_px, at_least=1)
        check_fraction("OracleConfig", "min_mask_area_ratio", self.min_mask_area_ratio, high_open=True)
        low, high = self.confidence_range
        if not 0.0 <= low <= high <= 1.0:
            raise ConfigError(
                f"OracleConfig.confidence_range must satisfy 0 <= low <= high <= 1, got {self.confidence_range}"
            )


def _category(name: str) -> str:
    category = name.strip().lower()
    if not category:
        raise ConfigError(f"category names must not be empty, got {name!r}")
    return category


@dataclass(frozen=True, slots=True, eq=False)
class _InstanceRegions:
    """The visible instances of one frame.

    Attributes:
        ids: ``(K,)`` instance ids > 0, increasing.
        areas_px: ``(K,)`` mask areas in pixels.
        valid_depth_px: ``(K,)`` mask pixels with a valid depth.
        slices: ``K`` ``(rows, cols)`` slices of the instances' boxes.
        compact: ``(H, W)`` label image, ``k + 1`` where ``ids[k]`` is seen, 0 elsewhere.
    """

    ids: NDArray[np.int64]
    areas_px: NDArray[np.int64]
    valid_depth_px: NDArray[np.int64]
    slices: list[tuple[slice, slice]]
    compact: NDArray[np.int64]


def _instance_regions(instance_ids: NDArray[np.int32], valid_depth: NDArray[np.bool_]) -> _InstanceRegions:
    """Group the ``(H, W)`` id buffer by instance; ``valid_depth`` is the ``(H, W)`` usable-depth mask."""
    if instance_ids.size and int(instance_ids.min()) < 0:
        raise FormatError(f"instance ids must be non-negative (0 = none), got {int(instance_ids.min())}")
    values = np.unique(instance_ids)
    # Each id's position among the sorted distinct ids: np.unique's inverse, without its argsort.
    inverse = np.searchsorted(values, instance_ids)
    counts = np.bincount(inverse.ravel(), minlength=values.size)
    valid = np.bincount(inverse.ravel(), weights=valid_depth.ravel(), minlength=values.size).astype(np.int64)
    if values.size and values[0] == 0:
        values, counts, valid, compact = values[1:], counts[1:], valid[1:], inverse
    else:
        compact = inverse + 1
    # A 2-D label image: one (rows, cols) pair per label.
    slices = cast("list[tuple[slice, slice]]", ndimage.find_objects(compact, max_label=values.size))
    return _InstanceRegions(values.astype(np.int64), counts, valid, slices, compact)


class OracleDetector:
    """A :class:`~obsgraph.perception.base.Detector` that reads ground-truth instance ids.

    Args:
        labels: instance id -> category name, for every id that can appear (the caller passes its
            house's or dataset's table; names are lower-cased).
        config: filters and noise.
        confusions: category -> similar categories a noisy detector may report instead.
        background: categories that are never reported.

    >>> import numpy as np
    >>> from obsgraph.core import Intrinsics, Observation, Pose
    >>> ids = np.zeros((8, 8), np.int32); ids[2:6, 1:4] = 7
    >>> obs = Observation(np.zeros((8, 8, 3), np.uint8), np.ones((8, 8), np.float32), Pose.identity(),
    ...                   Intrinsics(8.0, 8.0, 4.0, 4.0, 8, 8), instance_ids=ids)
    >>> [(d.label, d.box_xyxy) for d in OracleDetector({7: "Chair"}, OracleConfig(min_mask_area_px=1)).detect(obs)]
    [('chair', (1, 2, 4, 6))]
    """

    def __init__(
        self,
        labels: Mapping[int, str],
        config: OracleConfig = OracleConfig(),
        confusions: Mapping[str, Sequence[str]] | None = None,
        background: Collection[str] = DEFAULT_BACKGROUND,
    ) -> None:
        self.config = config
        self._labels = {int(instance): _category(name) for instance, name in labels.items()}
        self._confusions: dict[str, tuple[str, ...]] = {}
        for name, similar in (confusions or {}).items():
            category = _category(name)
            others = dict.fromkeys(_category(other) for other in similar)  # ordered, without repeats
            self._confusions[category] = tuple(other for other in others if other != category)
        self.background: frozenset[str] = frozenset(_category(name) for name in background)

    def find_label(self, instance_id: int) -> str | None:
        """The true category of ``instance_id``, or None when the table does not have it."""
        return self._labels.get(int(instance_id))

    def detect(self, observation: Observation) -> list[Detection]:
        """The detections of ``observation``, in increasing instance id (see the module doc).

        Raises:
            FormatError: the frame has no instance ids, or shows an id the label table lacks.
        """
        if observation.instance_ids is None:
            raise FormatError(
                "the oracle detector needs ground-truth instance ids (Observation.instance_ids); "
                "for frames without them use a learned detector: pip install 'obsgraph[perception]'"
            )
        if observation.frame_index < 0:
            raise FormatError(f"frame_index must be non-negative, got {observation.frame_index}")
        regions = _instance_regions(observation.instance_ids, observation.valid_depth)
        unknown = [int(i) for i in regions.ids if int(i) not in self._labels]
        if unknown:
            raise FormatError(f"instance id(s) {unknown} are visible but have no label in the oracle's table")
        height, width = observation.instance_ids.shape
        min_area_px = max(self.config.min_mask_area_px, self.config.min_mask_area_ratio * height * width)
        detections = []
        for k, instance in enumerate(regions.ids.tolist()):
            if regions.areas_px[k] < min_area_px or regions.valid_depth_px[k] == 0:
                continue
            label, confidence = self._noisy_label_and_confidence(observation.frame_index, instance)
            if label is None or label in self.background or confidence < self.config.min_confidence:
                continue
            rows, cols = regions.slices[k]
            detections.append(
                Detection(
                    frame_index=observation.frame_index,
                    mask=regions.compact == k + 1,
                    box_xyxy=(cols.start, rows.start, cols.stop, rows.stop),
                    label=label,
                    confidence=confidence,
                    instance_id=instance,
                )
            )
        return detections

    def _noisy_label_and_confidence(self, frame_index: int, instance: int) -> tuple[str | None, float]:
        """``(label, confidence)`` after noise; the label is None for a missed instance.

        Every call draws the same four numbers in the same order, so changing one rate leaves the
        other decisions of the instance unchanged.
        """
        rng = np.random.default_rng((self.config.seed, frame_index, instance))
        miss_u, confusion_u, choice_u, confidence_u = rng.random(4)
        low, high = self.config.confidence_range
        confidence = float(low + (high - low) * confidence_u)
        if miss_u < self.config.miss_rate:
            return None, confidence
        label = self._labels[instance]
        similar = self._confusions.get(label, ())
        if similar and confusion_u < self.config.confusion_rate:
            label = similar[int(choice_u * len(similar))]
        return label, confidence


def make_oracle_detector(
    *,
    labels: Mapping[int, str],
    confusions: Mapping[str, Sequence[str]] | None = None,
    background: Collection[str] = DEFAULT_BACKGROUND,
    **config: Any,
) -> OracleDetector:
    """The ``"oracle"`` entry of :data:`~obsgraph.core.registry.DETECTORS`: an
    :class:`OracleDetector` over ``labels`` (instance id -> category), ``config`` being
    :class:`OracleConfig`'s fields as plain data.

    >>> make_oracle_detector(labels={7: "chair"}, miss_rate=0.5).config.miss_rate
    0.5

    Raises:
        ConfigError: an unknown or bad config value.
    """
    return OracleDetector(labels, config_from_dict(OracleConfig, config), confusions, background)
