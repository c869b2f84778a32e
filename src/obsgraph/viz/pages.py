"""What the HTML pages of :mod:`obsgraph.viz` share: jinja2 templates and image files beside the page.

The pages are rendered from the templates in ``obsgraph/viz/templates`` (package data) with
autoescaping on, so every text from a graph or a trace is escaped where it is written. Images are
files next to the page, never inline: a page names each one by its relative path, with its width
and height and ``loading="lazy"``, so that it lays out at once and fetches only the pictures that
scroll into view. :class:`PageFile` pairs what the page says about a picture
(:class:`PageImage`) with how to draw it, so a page can be rendered without drawing its pictures
and a writer draws each once.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.errors import ConfigError

if TYPE_CHECKING:
    import jinja2

__all__ = [
    "IMAGES_DIR",
    "PageFile",
    "PageImage",
    "clear_page_images",
    "fit_size",
    "fitted",
    "render_page",
    "write_page_files",
]

#: The folder, next to a page, that holds its pictures (the map excepted).
IMAGES_DIR = "images"
#: Names of the picture files the pages write into :data:`IMAGES_DIR` (node ids, the placeholder).
_PAGE_IMAGE_NAME = re.compile(r"(?:[A-Z]+\d+|no_image)\.(?:jpg|png)")


@dataclass(frozen=True, slots=True)
class PageImage:
    """A picture as a page names it.

    Attributes:
        src: its path relative to the page (``images/V3.jpg``).
        width: its width in pixels (the ``<img>``'s ``width``).
        height: its height in pixels.
        alt: the text that stands for it.
    """

    src: str
    width: int
    height: int
    alt: str = ""


@dataclass(frozen=True, slots=True)
class PageFile:
    """A picture of a page and how to draw it.

    Attributes:
        image: what the page says about it; its ``src`` is where it is written, relative to the
            page's folder, and its size is that of the drawn picture.
        draw: makes the picture (RGB).
        jpeg_quality: the JPEG quality when ``src`` ends in ``.jpg``.
    """

    image: PageImage
    draw: Callable[[], Image.Image]
    jpeg_quality: int = 85


def fit_size(width: int, height: int, side_px: int) -> tuple[int, int]:
    """The size of a ``width`` x ``height`` picture scaled (up or down) so that its longer side is
    ``side_px``, keeping its aspect ratio (each side at least 1 pixel)."""
    if width < 1 or height < 1 or side_px < 1:
        raise ConfigError(f"need positive sizes, got {width} x {height} to fit in {side_px}")
    scale = side_px / max(width, height)
    return max(1, round(width * scale)), max(1, round(height * scale))


def fitted(pixels: NDArray[np.uint8], side_px: int) -> Image.Image:
    """An ``(H, W, 3)`` picture scaled to :func:`fit_size`: upscaled with nearest-neighbour
    sampling when it grows by 2x or more (small crops stay sharp, their pixels plain to see),
    else resampled bilinearly."""
    array = np.ascontiguousarray(pixels)
    height, width = array.shape[:2]
    size = fit_size(width, height, side_px)
    grows = size[0] >= 2 * width
    resample = Image.Resampling.NEAREST if grows else Image.Resampling.BILINEAR
    return Image.fromarray(array).resize(size, resample)


@functools.cache
def _environment() -> jinja2.Environment:
    import jinja2  # imported when a page is written, not when the CLI starts

    return jinja2.Environment(
        loader=jinja2.PackageLoader("obsgraph.viz", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def render_page(template: str, **context: Any) -> str:
    """The page ``template`` (a file name in ``obsgraph/viz/templates``) rendered with
    ``context``; every value is escaped unless the template says otherwise, and a name the
    template uses but ``context`` lacks is an error (:class:`jinja2.UndefinedError`)."""
    return _environment().get_template(template).render(**context)


def clear_page_images(folder: str | Path) -> None:
    """Remove the picture files an earlier page wrote into ``folder/images`` (the names the
    pages write; other files are left alone)."""
    images = Path(folder) / IMAGES_DIR
    if not images.is_dir():
        return
    for path in images.iterdir():
        if path.is_file() and _PAGE_IMAGE_NAME.fullmatch(path.name):
            path.unlink()


def write_page_files(folder: str | Path, files: Iterable[PageFile]) -> list[Path]:
    """Draw and write each picture to ``folder / file.image.src`` (PNG or JPEG by its suffix),
    once per path; returns the paths written.

    Raises:
        ConfigError: a picture's drawn size is not the size its page names.
    """
    written: dict[str, Path] = {}
    for file in files:
        if file.image.src in written:
            continue
        path = Path(folder) / file.image.src
        path.parent.mkdir(parents=True, exist_ok=True)
        picture = file.draw().convert("RGB")
        if picture.size != (file.image.width, file.image.height):
            raise ConfigError(
                f"{file.image.src}: drawn {picture.size}, the page names {(file.image.width, file.image.height)}"
            )
        if path.suffix == ".jpg":
            picture.save(path, format="JPEG", quality=file.jpeg_quality)
        else:
            picture.save(path, format="PNG")
        written[file.image.src] = path
    return list(written.values())
