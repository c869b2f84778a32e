"""Local model weights: where to get them and how a missing or unloadable file is reported.

The model backends never download weights. The ultralytics ones (the YOLO-World detector in
``perception``, the SAM segmenter in ``exploration``, which may not import each other) share
these hints, the check that a configured file exists, and the exceptions that mean "this file is
not weights this library can load".
"""

from __future__ import annotations

import pickle
from pathlib import Path

from obsgraph.core.errors import ConfigError

__all__ = ["SAM_WEIGHTS_HINT", "WEIGHTS_LOAD_ERRORS", "YOLO_WORLD_WEIGHTS_HINT", "get_weights_file"]

#: What to download for a YOLO-World weights setting.
YOLO_WORLD_WEIGHTS_HINT = (
    "download YOLO-World weights for ultralytics, e.g. yolov8s-worldv2.pt from "
    "https://github.com/ultralytics/assets/releases, and pass its path"
)
#: What to download for a SAM weights setting.
SAM_WEIGHTS_HINT = (
    "download SAM weights for ultralytics, e.g. sam2.1_b.pt from "
    "https://github.com/ultralytics/assets/releases, and pass its path"
)

#: What torch and ultralytics raise on a weights file they cannot load (garbage bytes give
#: pickle's UnpicklingError, an empty file EOFError, a broken archive RuntimeError).
WEIGHTS_LOAD_ERRORS: tuple[type[Exception], ...] = (
    pickle.UnpicklingError,
    EOFError,
    RuntimeError,
    OSError,
    ValueError,
    KeyError,
    TypeError,
    AttributeError,
    NotImplementedError,
)


def get_weights_file(path: str | None, setting: str, hint: str) -> Path:
    """The existing local file ``path`` names (``~`` expanded).

    Args:
        path: the configured path, or None when it was not set.
        setting: the setting's name for messages (``"YoloWorldDetectorConfig.weights_path"``).
        hint: what to download (e.g. :data:`YOLO_WORLD_WEIGHTS_HINT`).

    Raises:
        ConfigError: ``path`` is None or names no file; the message carries ``hint``.
    """
    if path is None:
        raise ConfigError(f"{setting} is not set: {hint}")
    weights = Path(path).expanduser()
    if not weights.is_file():
        raise ConfigError(f"{setting}: no weights file at {weights} ({hint})")
    return weights
