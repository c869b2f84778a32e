"""Embedders: the offline colour-histogram embedder, the open_clip backend and the factory."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from obsgraph.core import BackendUnavailable, ConfigError, Detection, FormatError
from obsgraph.perception.base import Embedder, ImageTextEmbedder, crop_detection
from obsgraph.perception.clip import OpenClipEmbedder
from obsgraph.perception.embedders import ColorHistogramConfig, ColorHistogramEmbedder, make_embedder

RED, BLUE, GREEN = (255, 0, 0), (0, 0, 255), (0, 200, 0)


def _solid(rgb: tuple[int, int, int], height: int = 8, width: int = 8) -> np.ndarray:
    return np.broadcast_to(np.array(rgb, np.uint8), (height, width, 3)).copy()


def _halves(left: tuple[int, int, int], right: tuple[int, int, int]) -> np.ndarray:
    crop = _solid(left)
    crop[:, 4:] = right
    return crop


def test_shape_dtype_and_unit_rows() -> None:
    embedder = ColorHistogramEmbedder()
    assert isinstance(embedder, Embedder) and not isinstance(embedder, ImageTextEmbedder)
    assert not embedder.has_text
    assert embedder.dim == 64 + 5 * 8 * 4 * 4  # the label part, then the histograms
    rng = np.random.default_rng(0)
    crops = [rng.integers(0, 256, size, dtype=np.uint8) for size in [(1, 1, 3), (7, 13, 3), (64, 64, 3)]]
    vectors = embedder.embed_images(crops)
    assert vectors.shape == (3, 704) and vectors.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, rtol=1e-6)
    assert not vectors[:, :64].any()  # plain images carry no label
    assert embedder.embed_images([]).shape == (0, 704)


def test_identical_crops_have_cosine_one_and_red_blue_zero() -> None:
    vectors = ColorHistogramEmbedder().embed_images([_solid(RED), _solid(RED), _solid(BLUE)])
    assert vectors[0] @ vectors[1] == pytest.approx(1.0)
    assert vectors[0] @ vectors[2] == pytest.approx(0.0, abs=1e-6)


def test_same_colours_in_another_layout_differ() -> None:
    """Each of the 4 grid cells is one-hot (norm 1), the global cell is half/half (norm^2 0.5):
    swapping the halves keeps only the global overlap, 0.5 / 4.5 = 1/9."""
    vectors = ColorHistogramEmbedder().embed_images([_halves(RED, BLUE), _halves(BLUE, RED)])
    assert vectors[0] @ vectors[1] == pytest.approx(1 / 9, rel=1e-5)
    without_grid = ColorHistogramEmbedder(ColorHistogramConfig(grid_rows=1, grid_cols=1, include_global=False))
    vectors = without_grid.embed_images([_halves(RED, BLUE), _halves(BLUE, RED)])
    assert vectors[0] @ vectors[1] == pytest.approx(1.0)


def test_hue_bins_are_centred_on_red() -> None:
    vectors = ColorHistogramEmbedder().embed_images([_solid((255, 0, 20)), _solid((255, 20, 0))])
    assert vectors[0] @ vectors[1] == pytest.approx(1.0)


def test_mask_excludes_background_pixels() -> None:
    object_on_blue = _solid(BLUE, 12, 12)
    object_on_blue[3:9, 3:9] = RED
    mask = np.zeros((12, 12), bool)
    mask[3:9, 3:9] = True
    embedder = ColorHistogramEmbedder()
    red = embedder.embed_images([_solid(RED)])[0]
    masked = embedder.embed_images([object_on_blue], [mask])[0]
    unmasked = embedder.embed_images([object_on_blue])[0]
    assert masked @ red == pytest.approx(1.0)
    assert unmasked @ red < 0.5


def test_embed_crops_uses_the_box_crop_and_the_mask() -> None:
    frame = _solid(BLUE, 20, 30)
    frame[5:10, 12:20] = RED
    frame[0:3, 0:3] = GREEN
    mask = np.zeros((20, 30), bool)
    mask[5:10, 12:20] = True
    mask[9, 12] = False
    detection = Detection(frame_index=0, mask=mask, box_xyxy=(12, 5, 20, 10), label="box", confidence=0.9)
    crop, crop_mask = crop_detection(frame, detection)
    assert crop.shape == (5, 8, 3) and crop_mask.sum() == 39
    embedder = make_embedder("histogram", label_weight=0.0)
    vectors = embedder.embed_crops(frame, [detection, detection])
    np.testing.assert_array_equal(vectors, embedder.embed_images([crop, crop], [crop_mask, crop_mask]))
    assert vectors[0] @ embedder.embed_images([_solid(RED)])[0] == pytest.approx(1.0)
    assert embedder.embed_crops(frame, []).shape == (0, embedder.dim)


def test_detection_crops_of_one_label_agree_as_clip_crops_of_one_kind_do() -> None:
    """A door seen from two sides: colours that disagree, one label. The label part (weight w)
    keeps the crops' cosine at w + (1 − w)·cos(histograms); other labels get only the histograms'."""
    frame = _solid(BLUE, 20, 40)
    frame[:, 20:] = RED
    left, right = np.zeros((20, 40), bool), np.zeros((20, 40), bool)
    left[:, :20], right[:, 20:] = True, True
    door_a = Detection(frame_index=0, mask=left, box_xyxy=(0, 0, 20, 20), label="door", confidence=0.9)
    door_b = Detection(frame_index=0, mask=right, box_xyxy=(20, 0, 40, 20), label="door", confidence=0.9)
    sofa = Detection(frame_index=0, mask=left, box_xyxy=(0, 0, 20, 20), label="sofa", confidence=0.9)
    embedder = ColorHistogramEmbedder()
    a, b, c = embedder.embed_crops(frame, [door_a, door_b, sofa])
    np.testing.assert_allclose([np.linalg.norm(a), np.linalg.norm(c)], 1.0, rtol=1e-6)
    plain = make_embedder("histogram", label_weight=0.0).embed_crops(frame, [door_a, door_b])
    assert plain[0] @ plain[1] == pytest.approx(0.0, abs=1e-6)  # colours alone: two objects
    assert a @ b == pytest.approx(0.75)  # the same kind of thing
    assert a @ c == pytest.approx(0.25)  # same pixels, another label: only the histograms agree
    with pytest.raises(ConfigError):
        make_embedder("histogram", label_weight=1.0)


def test_crop_detection_padding_is_clipped_to_the_image() -> None:
    mask = np.zeros((10, 10), bool)
    mask[1:4, 6:9] = True
    detection = Detection(frame_index=0, mask=mask, box_xyxy=(6, 1, 9, 4), label="x", confidence=0.5)
    crop, crop_mask = crop_detection(np.zeros((10, 10, 3), np.uint8), detection, padding_px=2)
    assert crop.shape == (6, 6, 3) and crop_mask.shape == (6, 6) and crop_mask.sum() == 9  # rows 0:6, cols 4:10
    with pytest.raises(FormatError, match="does not match"):
        crop_detection(np.zeros((9, 10, 3), np.uint8), detection)


def test_deterministic() -> None:
    rng = np.random.default_rng(3)
    crops = [rng.integers(0, 256, (16, 20, 3), dtype=np.uint8) for _ in range(4)]
    first = ColorHistogramEmbedder().embed_images(crops)
    np.testing.assert_array_equal(first, ColorHistogramEmbedder().embed_images(crops))
    np.testing.assert_array_equal(first[2:], ColorHistogramEmbedder().embed_images(crops[2:]))


def test_rgb_space_and_grid_change_the_dimension() -> None:
    embedder = make_embedder(
        "histogram", color_space="rgb", bins_per_channel=[4, 4, 4], grid_rows=3, grid_cols=1, label_weight=0.0
    )
    assert embedder.dim == 4 * 64
    vectors = embedder.embed_images([_solid(RED), _solid((250, 5, 5)), _solid(GREEN)])
    assert vectors[0] @ vectors[1] == pytest.approx(1.0)
    assert vectors[0] @ vectors[2] == pytest.approx(0.0, abs=1e-6)


def test_bad_inputs_raise_format_errors() -> None:
    embedder = ColorHistogramEmbedder()
    with pytest.raises(FormatError, match="crop 1"):
        embedder.embed_images([_solid(RED), np.zeros((4, 4, 3), np.float32)])
    with pytest.raises(FormatError, match="crop 0"):
        embedder.embed_images([np.zeros((0, 4, 3), np.uint8)])
    with pytest.raises(FormatError, match="mask 0 must be"):
        embedder.embed_images([_solid(RED)], [np.ones((4, 4), bool)])
    with pytest.raises(FormatError, match="selects no pixel"):
        embedder.embed_images([_solid(RED)], [np.zeros((8, 8), bool)])
    with pytest.raises(FormatError, match="2 masks for 1 crops"):
        embedder.embed_images([_solid(RED)], [np.ones((8, 8), bool)] * 2)


@pytest.mark.parametrize(
    "options", [{"colour_space": "hsv"}, {"color_space": "lab"}, {"bins_per_channel": [8, 0, 4]}, {"grid_rows": 0}]
)
def test_histogram_options_are_strict(options: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        make_embedder("histogram", **options)


def test_unknown_embedder_name() -> None:
    with pytest.raises(ConfigError, match="histogram"):
        make_embedder("resnet")


def test_clip_without_weights_says_what_to_download() -> None:
    with pytest.raises(ConfigError, match=r"laion2b_s34b_b79k.*local-dir:"):
        OpenClipEmbedder()
    with pytest.raises(ConfigError, match="never downloads"):
        make_embedder("clip")
    with pytest.raises(ConfigError, match="not a local file"):
        OpenClipEmbedder(pretrained="laion2b_s34b_b79k")


def test_clip_local_dir_needs_a_config_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="open_clip_config.json"):
        OpenClipEmbedder(pretrained=f"local-dir:{tmp_path}")


def test_clip_options_are_strict() -> None:
    with pytest.raises(ConfigError):
        make_embedder("clip", weights="x.bin")
    with pytest.raises(ConfigError, match="batch_size"):
        OpenClipEmbedder(pretrained="x.bin", batch_size=0)


def test_clip_missing_backend_names_the_extra(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    weights = tmp_path / "open_clip_pytorch_model.bin"
    weights.write_bytes(b"not read before open_clip is imported")
    monkeypatch.setitem(sys.modules, "open_clip", None)  # makes `import open_clip` raise ImportError
    with pytest.raises(BackendUnavailable, match=r"pip install 'obsgraph\[perception\]'") as caught:
        make_embedder("clip", pretrained=str(weights))
    assert (caught.value.backend, caught.value.extra) == ("open_clip", "perception")


@pytest.mark.slow
def test_clip_with_local_weights(tmp_path: Path) -> None:
    """Random ViT-B-32 weights saved locally, loaded as a file and as a local-dir folder."""
    open_clip = pytest.importorskip("open_clip")
    torch = pytest.importorskip("torch")
    safetensors_torch = pytest.importorskip("safetensors.torch")
    torch.manual_seed(0)
    model = open_clip.create_model("ViT-B-32")
    weights = tmp_path / "weights.pt"
    torch.save(model.state_dict(), weights)
    folder = tmp_path / "folder"
    folder.mkdir()
    tensors = {name: tensor.contiguous() for name, tensor in model.state_dict().items()}
    safetensors_torch.save_file(tensors, folder / "open_clip_model.safetensors")
    (folder / "open_clip_config.json").write_text(json.dumps({"model_cfg": open_clip.get_model_config("ViT-B-32")}))

    embedder = OpenClipEmbedder("ViT-B-32", pretrained=str(weights), batch_size=2)
    dim = open_clip.get_model_config("ViT-B-32")["embed_dim"]
    assert isinstance(embedder, ImageTextEmbedder) and embedder.has_text and embedder.dim == dim
    rng = np.random.default_rng(0)
    crops = [rng.integers(0, 256, (30 + 5 * i, 40, 3), dtype=np.uint8) for i in range(3)]
    images = embedder.embed_images(crops)
    texts = embedder.embed_texts(["a red chair", "a sofa", "a lamp"])
    for vectors in (images, texts):
        assert vectors.shape == (3, dim) and vectors.dtype == np.float32
        np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, rtol=1e-5)
    np.testing.assert_allclose(images[0], embedder.embed_images(crops[:1])[0], atol=1e-5)
    frame = rng.integers(0, 256, (60, 90, 3), dtype=np.uint8)
    mask = np.zeros((60, 90), bool)
    mask[20:40, 30:50] = True
    detection = Detection(frame_index=0, mask=mask, box_xyxy=(30, 20, 50, 40), label="x", confidence=0.5)
    padded = embedder.embed_crops(frame, [detection])  # 20 px of context, clipped at the top border
    np.testing.assert_allclose(padded, embedder.embed_images([frame[0:60, 10:70]]), atol=1e-5)
    from_folder = make_embedder("clip", pretrained=f"local-dir:{folder}")
    np.testing.assert_allclose(from_folder.embed_images(crops), images, atol=1e-5)
    with pytest.raises(ConfigError, match="could not load"):
        OpenClipEmbedder("ViT-B-16", pretrained=str(weights))
