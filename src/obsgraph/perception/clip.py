"""[perception] open_clip image–text embedder, loaded from local weights only.

3D-Mem embeds its crops with open_clip ViT-B-32 ``laion2b_s34b_b79k`` (``../shared/reference/
3dmem.md`` §1.3: box crops padded by 20 px, L2-normalised). :class:`OpenClipEmbedder` does the
same but never downloads: ``pretrained`` is either

- a checkpoint file (``.bin``, ``.pt``, ``.pth`` or ``.safetensors``) for the built-in
  architecture ``model_name``, handed to ``open_clip.create_model_and_transforms(model_name,
  pretrained=<file>)``; or
- ``"local-dir:<folder>"``, a folder holding ``open_clip_config.json`` (``{"model_cfg": ...,
  "preprocess_cfg": ...}``) and the weights (e.g. ``open_clip_model.safetensors``), handed to
  ``open_clip.create_model_and_transforms("local-dir:<folder>")``; ``model_name`` is then ignored,
  the folder's config defines the model.

torch and open_clip are imported when the embedder is constructed, never at module import.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.checks import check_int
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import BackendUnavailable, ConfigError
from obsgraph.core.observation import Detection
from obsgraph.perception.base import as_rgb_crops, crop_detection

__all__ = ["LOCAL_DIR_PREFIX", "WEIGHTS_HINT", "OpenClipConfig", "OpenClipEmbedder", "make_clip_embedder"]

#: open_clip's prefix for loading a model (config and weights) from a local folder.
LOCAL_DIR_PREFIX = "local-dir:"

#: What to download, and how to pass it, when no weights are given.
WEIGHTS_HINT = (
    "download 3D-Mem's open_clip ViT-B-32 weights (tag laion2b_s34b_b79k) from "
    "https://huggingface.co/laion/CLIP-ViT-B-32-laion2B-s34B-b79K and pass either the file "
    "open_clip_pytorch_model.bin as pretrained='/path/to/open_clip_pytorch_model.bin' (with "
    "model_name='ViT-B-32'), or a folder holding open_clip_config.json and "
    "open_clip_model.safetensors as pretrained='local-dir:/path/to/folder'"
)


@dataclass(frozen=True, slots=True)
class OpenClipConfig:
    """Settings of :class:`OpenClipEmbedder`.

    Attributes:
        model_name: open_clip architecture name (e.g. ``"ViT-B-32"``; OpenAI's own checkpoints
            need ``"ViT-B-32-quickgelu"``); ignored with a ``local-dir:`` ``pretrained``.
        pretrained: local checkpoint file, or ``"local-dir:<folder>"``; required.
        device: torch device, e.g. ``"cpu"`` or ``"cuda"``.
        crop_padding_px: pixels of context added around a detection's box (3D-Mem: 20).
        batch_size: crops or texts per forward pass.
    """

    model_name: str = "ViT-B-32"
    pretrained: str | None = None
    device: str = "cpu"
    crop_padding_px: int = 20
    batch_size: int = 32

    def __post_init__(self) -> None:
        check_int("OpenClipConfig", "crop_padding_px", self.crop_padding_px, at_least=0)
        check_int("OpenClipConfig", "batch_size", self.batch_size, at_least=1)


def _weights_source(pretrained: str | None) -> tuple[Path, bool]:
    """``(path, is_local_dir)`` of the weights named by ``pretrained``, checked to exist."""
    if pretrained is None:
        raise ConfigError(f"OpenClipEmbedder needs local weights and never downloads them: {WEIGHTS_HINT}")
    if pretrained.startswith(LOCAL_DIR_PREFIX):
        folder = Path(pretrained[len(LOCAL_DIR_PREFIX) :]).expanduser()
        if not (folder / "open_clip_config.json").is_file():
            raise ConfigError(f"{pretrained!r}: {folder} has no open_clip_config.json; {WEIGHTS_HINT}")
        return folder, True
    path = Path(pretrained).expanduser()
    if not path.is_file():
        raise ConfigError(
            f"pretrained={pretrained!r} is not a local file (pretrained tags would download); {WEIGHTS_HINT}"
        )
    return path, False


class OpenClipEmbedder:
    """An :class:`~obsgraph.perception.base.ImageTextEmbedder` backed by open_clip.

    Args:
        model_name: open_clip architecture, e.g. ``"ViT-B-32"``.
        pretrained: a local checkpoint file or ``"local-dir:<folder>"`` (see the module doc).
        device: torch device.
        crop_padding_px: context pixels around each detection box in :meth:`embed_crops`.
        batch_size: crops or texts per forward pass.

    Raises:
        ConfigError: no weights given (the message says what to download), the weights are
            missing, or open_clip cannot build the model from them.
        BackendUnavailable: open_clip or torch is not installed
            (``pip install 'obsgraph[perception]'``).
    """

    def __init__(
        self,
        model_name: str = "ViT-B-32",
        pretrained: str | None = None,
        device: str = "cpu",
        crop_padding_px: int = 20,
        batch_size: int = 32,
    ) -> None:
        self.config = OpenClipConfig(model_name, pretrained, device, crop_padding_px, batch_size)
        weights, is_local_dir = _weights_source(pretrained)
        try:
            import open_clip
            import torch
        except ImportError as exc:
            raise BackendUnavailable("open_clip", "perception", str(exc)) from exc
        spec = f"{LOCAL_DIR_PREFIX}{weights}" if is_local_dir else model_name
        try:
            model_config = open_clip.get_model_config(spec)
        except (ValueError, OSError) as exc:
            raise ConfigError(f"open_clip could not read the model config of {spec!r}: {exc}") from exc
        if model_config is None:
            raise ConfigError(f"open_clip has no model {model_name!r} (see open_clip.list_models())")
        try:
            model, _, preprocess = open_clip.create_model_and_transforms(
                spec, pretrained=None if is_local_dir else str(weights), device=device
            )
            tokenizer = open_clip.get_tokenizer(spec)
        except (RuntimeError, ValueError, OSError, KeyError) as exc:
            raise ConfigError(f"open_clip could not load {spec!r} from {weights}: {exc}") from exc
        model.eval()
        self._torch = torch
        self._device = device
        self._model = model
        self._preprocess = preprocess
        self._tokenizer = tokenizer
        self._dim = int(model_config["embed_dim"])

    @classmethod
    def from_config(cls, config: OpenClipConfig) -> OpenClipEmbedder:
        """Build from an :class:`OpenClipConfig`."""
        return cls(**{f.name: getattr(config, f.name) for f in fields(config)})

    @property
    def dim(self) -> int:
        """Length of every embedding (the model's ``embed_dim``, 512 for ViT-B-32)."""
        return self._dim

    @property
    def has_text(self) -> bool:
        """Always True: CLIP embeds texts into the image space."""
        return True

    def embed_images(self, crops: Sequence[NDArray[np.uint8]]) -> NDArray[np.float32]:
        """Embed ``N`` ``(h, w, 3)`` uint8 RGB crops as ``(N, dim)`` float32 unit rows (the model's
        own resize, centre crop and normalisation are applied)."""
        images = [self._preprocess(Image.fromarray(crop)) for crop in as_rgb_crops(crops)]
        return self._encode(images, lambda batch: self._model.encode_image(self._torch.stack(batch).to(self._device)))

    def embed_crops(self, image: NDArray[np.uint8], detections: Sequence[Detection]) -> NDArray[np.float32]:
        """Embed each detection's box crop of ``image`` padded by ``crop_padding_px`` (no mask
        applied: CLIP sees the context, as in 3D-Mem); ``(len(detections), dim)`` unit rows."""
        padding = self.config.crop_padding_px
        return self.embed_images([crop_detection(image, d, padding)[0] for d in detections])

    def embed_texts(self, texts: Sequence[str]) -> NDArray[np.float32]:
        """Embed ``N`` texts as ``(N, dim)`` float32 unit rows in the image space."""
        return self._encode(list(texts), lambda batch: self._model.encode_text(self._tokenizer(batch).to(self._device)))

    def _encode(self, items: list[Any], forward: Callable[[list[Any]], Any]) -> NDArray[np.float32]:
        torch = self._torch
        rows = [np.zeros((0, self._dim), dtype=np.float32)]
        with torch.inference_mode():
            for start in range(0, len(items), self.config.batch_size):
                features = forward(items[start : start + self.config.batch_size]).float()
                features = torch.nn.functional.normalize(features, dim=-1)
                rows.append(features.cpu().numpy().astype(np.float32))
        return np.concatenate(rows, axis=0)


def make_clip_embedder(*, pretrained: str | None = None, **config: Any) -> OpenClipEmbedder:
    """The ``"clip"`` entry of :data:`~obsgraph.core.registry.CROP_EMBEDDERS`: an
    :class:`OpenClipEmbedder` from the local weights ``pretrained``, ``config`` being the other
    fields of :class:`OpenClipConfig` as plain data.

    Raises:
        ConfigError: no or missing weights (the message says what to download), or a bad option.
        BackendUnavailable: open_clip or torch is not installed (``pip install 'obsgraph[perception]'``).
    """
    return OpenClipEmbedder.from_config(config_from_dict(OpenClipConfig, {"pretrained": pretrained, **config}))
