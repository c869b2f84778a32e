"""Frame pictures: depth through viridis, instance ids as stable distinct colours."""

from __future__ import annotations

import numpy as np
import pytest

from obsgraph.viz.frames import depth_to_rgb, ids_to_rgb


def test_depth_is_viridis_from_near_to_the_given_far_and_invalid_is_black() -> None:
    colormaps = pytest.importorskip("matplotlib").colormaps
    depth = np.array([[0.0, np.nan, 1.0, 2.0, 4.0]])
    rgb = depth_to_rgb(depth, max_depth_m=2.0)
    assert rgb.dtype == np.uint8 and rgb.shape == (1, 5, 3)
    assert (rgb[0, :2] == 0).all()
    np.testing.assert_array_equal(rgb[0, 2], colormaps["viridis"](0.5, bytes=True)[:3])
    np.testing.assert_array_equal(rgb[0, 3], rgb[0, 4])  # beyond max_depth_m clips to the far end
    np.testing.assert_array_equal(rgb[0, 3], colormaps["viridis"](1.0, bytes=True)[:3])
    assert (depth_to_rgb(np.zeros((2, 2))) == 0).all()


def test_ids_get_stable_distinct_colours_and_zero_is_black() -> None:
    ids = np.array([[0, 1, 2], [2, 1, 0]])
    rgb = ids_to_rgb(ids)
    assert (rgb[0, 0] == 0).all() and (rgb[1, 2] == 0).all()
    np.testing.assert_array_equal(rgb[0, 1], rgb[1, 1])
    assert not np.array_equal(rgb[0, 1], rgb[0, 2])
