"""Pictures of single frames: depth as a colour map, instance ids as distinct colours."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.errors import BackendUnavailable

__all__ = ["depth_to_rgb", "ids_to_rgb"]


def depth_to_rgb(depth: NDArray[np.floating], max_depth_m: float | None = None) -> NDArray[np.uint8]:
    """Colour-map a ``(H, W)`` depth image in metres with matplotlib's viridis; invalid pixels
    (0/NaN) are black.

    Near is dark blue, far is yellow; ``max_depth_m`` defaults to the 99th percentile of the
    valid depths.

    Raises:
        BackendUnavailable: matplotlib is not installed (the ``embedded`` extra).
    """
    try:
        from matplotlib import colormaps
    except ImportError as exc:
        raise BackendUnavailable("matplotlib", "embedded", str(exc)) from exc
    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    out = np.zeros((*d.shape, 3), dtype=np.uint8)
    if not valid.any():
        return out
    top = max_depth_m if max_depth_m is not None else float(np.percentile(d[valid], 99))
    out[valid] = colormaps["viridis"](np.clip(d[valid] / max(top, 1e-6), 0.0, 1.0), bytes=True)[:, :3]
    return out


def ids_to_rgb(instance_ids: NDArray[np.integer]) -> NDArray[np.uint8]:
    """Give every instance id a stable, distinct colour (id 0 = black)."""
    ids = np.asarray(instance_ids, dtype=np.int64)
    # A multiplicative hash spreads neighbouring ids over the colour cube.
    h = (ids * 2654435761) & 0xFFFFFF
    out = np.stack([(h >> 16) & 255, (h >> 8) & 255, h & 255], axis=-1).astype(np.uint8)
    out = (out // 2 + 96).astype(np.uint8)
    out[ids == 0] = 0
    return out
