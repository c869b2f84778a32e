"""Camera poses that are not rigid transforms, shared by the pose tests of every reader.

Each entry is ``(4×4 world_T_cam, words of the refusal)``; :func:`with_rotation` makes a pose of
a rotation block and a translation.
"""

from __future__ import annotations

import numpy as np


def with_rotation(rotation: np.ndarray, translation: tuple[float, float, float] = (1.0, 1.5, 0.5)) -> np.ndarray:
    """The 4×4 matrix with ``rotation`` as its 3×3 block and ``translation``."""
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = translation
    return m


#: Poses a reader must refuse: re-orthonormalising them would silently make up another pose.
NOT_RIGID = {
    "scaled": (with_rotation(1.5 * np.eye(3)), "not orthonormal"),
    "sheared": (with_rotation(np.array([[1.0, 0.3, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])), "not orthonormal"),
    "mirrored": (with_rotation(np.diag([1.0, 1.0, -1.0])), "reflection"),
}
