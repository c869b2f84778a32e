"""Pictures of single frames: depth as a colour map, instance ids as distinct colours."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["depth_to_rgb", "ids_to_rgb"]

#: Anchor colours of a perceptually ordered map (dark blue → teal → yellow), sampled from viridis.
_ANCHORS = np.array(
    [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], dtype=np.float64
)


def depth_to_rgb(depth: NDArray[np.floating], max_depth_m: float | None = None) -> NDArray[np.uint8]:
    """Colour-map a ``(H, W)`` depth image in metres; invalid pixels (0/NaN) are black.

    Near is dark blue, far is yellow; ``max_depth_m`` defaults to the 99th percentile of the
    valid depths.
    """
    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    out = np.zeros((*d.shape, 3), dtype=np.uint8)
    if not valid.any():
        return out
    top = max_depth_m if max_depth_m is not None else float(np.percentile(d[valid], 99))
    t = np.clip(d[valid] / max(top, 1e-6), 0.0, 1.0) * (len(_ANCHORS) - 1)
    lo = np.floor(t).astype(int).clip(0, len(_ANCHORS) - 2)
    frac = (t - lo)[:, None]
    out[valid] = np.round(_ANCHORS[lo] * (1 - frac) + _ANCHORS[lo + 1] * frac).astype(np.uint8)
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
