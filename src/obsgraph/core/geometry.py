"""Geometry vocabulary: rigid poses, pinhole intrinsics, back-projection and projection.

Conventions (DESIGN §3): metres and radians; world frame right-handed with z up; camera frame
OpenCV (x right, y down, z forward). A pose named ``a_T_b`` maps points from frame ``b`` to
frame ``a``; a camera pose is ``world_T_cam`` (camera-to-world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from obsgraph.core.documents import RecordDocument, record_document
from obsgraph.core.errors import FormatError

__all__ = [
    "Pose",
    "Intrinsics",
    "IntrinsicsDocument",
    "backproject",
    "project",
    "transform_points",
    "camera_pose_from_yaw_pitch",
    "base_pose",
    "heading_of",
    "is_base_pose",
    "check_rigid",
    "RIGID_TOL",
    "normalised_quaternion",
    "QUATERNION_NORM_TOL",
]

#: Default tolerance of :func:`check_rigid`: largest entry of ``|R·Rᵀ − I|`` and of the last
#: row's deviation from ``[0, 0, 0, 1]``.
RIGID_TOL = 1e-4
#: Default tolerance of :func:`normalised_quaternion` on ``| |q| − 1 |`` (rounding in text files).
QUATERNION_NORM_TOL = 1e-3

#: Rotation taking OpenCV camera axes to a z-up "body" frame looking along +x with zero pitch:
#: camera z (forward) -> body x, camera x (right) -> body -y, camera y (down) -> body -z.
_BODY_R_CV = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True, slots=True, eq=False)
class Pose:
    """A rigid transform ``a_T_b`` stored as a 4×4 float64 matrix.

    >>> p = Pose.from_translation([1.0, 2.0, 3.0])
    >>> (p @ p.inverse()).is_close(Pose.identity())
    True
    """

    matrix: NDArray[np.float64]

    def __post_init__(self) -> None:
        m = np.asarray(self.matrix, dtype=np.float64)
        if m.shape != (4, 4):
            raise FormatError(f"a pose is a 4x4 matrix, got shape {m.shape}")
        if not np.all(np.isfinite(m)):
            raise FormatError("a pose must be finite")
        if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], atol=1e-6):
            raise FormatError(f"the last row of a pose must be [0, 0, 0, 1], got {m[3]}")
        m = m.copy()
        m.setflags(write=False)
        object.__setattr__(self, "matrix", m)

    @classmethod
    def identity(cls) -> Pose:
        """The identity transform."""
        return cls(np.eye(4))

    @classmethod
    def from_rt(cls, rotation: ArrayLike, translation: ArrayLike) -> Pose:
        """Build from a 3×3 rotation matrix and a translation (metres)."""
        m = np.eye(4)
        m[:3, :3] = np.asarray(rotation, dtype=np.float64)
        m[:3, 3] = np.asarray(translation, dtype=np.float64)
        return cls(m)

    @classmethod
    def from_translation(cls, translation: ArrayLike) -> Pose:
        """A pure translation."""
        return cls.from_rt(np.eye(3), translation)

    @classmethod
    def from_quaternion(cls, translation: ArrayLike, quat_xyzw: ArrayLike) -> Pose:
        """Build from a translation and a quaternion in ``(x, y, z, w)`` order.

        Any non-zero quaternion is normalised silently; for quaternions read from files check
        their norm first with :func:`normalised_quaternion`.
        """
        q = np.asarray(quat_xyzw, dtype=np.float64)
        if q.shape != (4,) or not np.isfinite(q).all() or np.linalg.norm(q) < 1e-9:
            raise FormatError(f"not a quaternion (x, y, z, w): {q}")
        return cls.from_rt(Rotation.from_quat(q).as_matrix(), translation)

    @property
    def rotation(self) -> NDArray[np.float64]:
        """The 3×3 rotation block."""
        return self.matrix[:3, :3]

    @property
    def translation(self) -> NDArray[np.float64]:
        """The translation (metres): for ``world_T_cam``, the camera centre in the world."""
        return self.matrix[:3, 3]

    def quaternion_xyzw(self) -> NDArray[np.float64]:
        """The rotation as a unit quaternion ``(x, y, z, w)``."""
        return Rotation.from_matrix(self.rotation).as_quat()

    def inverse(self) -> Pose:
        """The inverse transform ``b_T_a``."""
        r = self.rotation
        m = np.eye(4)
        m[:3, :3] = r.T
        m[:3, 3] = -r.T @ self.translation
        return Pose(m)

    def __matmul__(self, other: Pose) -> Pose:
        """Compose: ``a_T_b @ b_T_c -> a_T_c``."""
        if not isinstance(other, Pose):
            return NotImplemented
        return Pose(self.matrix @ other.matrix)

    def transform(self, points: ArrayLike) -> NDArray[np.float64]:
        """Map ``(..., 3)`` points from frame b to frame a."""
        return transform_points(self, points)

    def is_close(self, other: Pose, atol: float = 1e-6) -> bool:
        """Whether two poses are equal up to ``atol`` in every matrix entry."""
        return bool(np.allclose(self.matrix, other.matrix, atol=atol))

    @property
    def yaw(self) -> float:
        """For a camera pose: heading of the optical axis in the world x–y plane (radians)."""
        forward = self.rotation[:, 2]
        return math.atan2(forward[1], forward[0])

    def to_list(self) -> list[list[float]]:
        """The matrix as nested lists (for JSON)."""
        rows: list[list[float]] = self.matrix.tolist()
        return rows

    def __repr__(self) -> str:
        t = np.round(self.translation, 3).tolist()
        return f"Pose(t={t}, yaw={math.degrees(self.yaw):.1f}deg)"


def check_rigid(matrix: ArrayLike, what: str, tol: float = RIGID_TOL) -> NDArray[np.float64]:
    """Check that ``matrix`` is a rigid 4×4 transform (a proper rotation and a translation).

    Call it where a pose enters from outside (a file, a document); :class:`Pose` itself does not
    check rotations, so that composing poses in loops stays cheap.

    >>> check_rigid(np.eye(4), "pose").shape
    (4, 4)
    >>> try:
    ...     check_rigid(np.diag([1.5, 1.5, 1.5, 1.0]), "pose")
    ... except FormatError:
    ...     print("refused")
    refused

    Args:
        matrix: the candidate ``a_T_b``.
        what: what the matrix is (file, frame), for the error message.
        tol: the largest accepted deviation of ``R·Rᵀ`` from ``I`` (any entry) and of the last
            row from ``[0, 0, 0, 1]``. An orthonormal block has ``det R = ±1``; the sign
            tells a rotation from a reflection, and the size is then within about 1.5 ``tol`` of 1.

    Returns:
        The matrix as a new float64 array, unchanged.

    Raises:
        FormatError: the matrix is not 4×4 numbers, not finite, its last row is not ``[0, 0, 0, 1]``,
            its rotation block is scaled or sheared (not orthonormal) or a reflection (det −1).
    """
    try:
        m = np.array(matrix, dtype=np.float64)
    except (TypeError, ValueError) as exc:  # ragged nested lists, non-numbers
        raise FormatError(f"{what}: a pose is a 4x4 matrix of numbers ({exc})") from exc
    if m.shape != (4, 4):
        raise FormatError(f"{what}: a pose is a 4x4 matrix, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise FormatError(f"{what}: a pose must be finite")
    if np.abs(m[3] - (0.0, 0.0, 0.0, 1.0)).max() > tol:
        raise FormatError(f"{what}: the last row of a pose must be [0, 0, 0, 1], got {m[3].tolist()}")
    r = m[:3, :3]
    error = float(np.abs(r @ r.T - np.eye(3)).max())
    if error > tol:
        raise FormatError(
            f"{what}: the rotation block is not orthonormal (max |R·Rᵀ − I| = {error:.3g} > {tol:g}): "
            "the pose is scaled or sheared, not rigid"
        )
    det = float(np.linalg.det(r))
    if det < 0.0:  # orthonormal within tol already bounds |det R − 1| by about 1.5 tol
        raise FormatError(
            f"{what}: the rotation block has determinant {det:.6g}, not +1: it is a reflection, not a rotation"
        )
    return m


def normalised_quaternion(quat_xyzw: ArrayLike, what: str, tol: float = QUATERNION_NORM_TOL) -> NDArray[np.float64]:
    """A quaternion ``(x, y, z, w)`` read from a file, divided by its norm if that is 1 within ``tol``.

    Text files round their quaternions, so a norm slightly off 1 is rounding; a norm further off
    means a corrupt or non-rotation entry.

    Raises:
        FormatError: not 4 finite numbers, or ``| |q| − 1 | > tol``.
    """
    q = np.asarray(quat_xyzw, dtype=np.float64)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise FormatError(f"{what}: not a quaternion (x, y, z, w): {q}")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > tol:
        raise FormatError(f"{what}: the quaternion {q.tolist()} has norm {norm:.6g}, not 1 (tolerance {tol:g})")
    return q / norm


def camera_pose_from_yaw_pitch(position: ArrayLike, yaw: float, pitch: float = 0.0) -> Pose:
    """A z-up world ``world_T_cam`` for a camera at ``position`` (metres).

    ``yaw`` (radians) turns the optical axis counter-clockwise from +x in the x–y plane;
    ``pitch`` (radians) tilts it, positive looking up. The image has no roll.
    """
    body = Rotation.from_euler("ZY", [yaw, -pitch]).as_matrix()
    return Pose.from_rt(body @ _BODY_R_CV, position)


def base_pose(position: ArrayLike, yaw: float) -> Pose:
    """A z-up base pose ``world_T_base`` (an agent standing on the floor): x axis along ``yaw``
    (radians), z axis up, at ``position`` — ``(x, y)`` on the floor z = 0, or ``(x, y, z)``."""
    p = np.asarray(position, dtype=np.float64)
    if p.shape not in ((2,), (3,)):
        raise FormatError(f"a base position is (x, y) or (x, y, z), got shape {p.shape}")
    c, s = math.cos(yaw), math.sin(yaw)
    z = float(p[2]) if p.shape == (3,) else 0.0
    return Pose.from_rt([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], [p[0], p[1], z])


def is_base_pose(pose: Pose) -> bool:
    """Whether ``pose`` is a z-up base pose (its third axis points up) rather than a camera pose."""
    return bool(pose.rotation[2, 2] > 0.99)


def heading_of(pose: Pose) -> float:
    """The heading (radians, counter-clockwise from +x) of a base pose (its x axis) or of a camera
    pose (its optical axis); 0 when that axis is vertical."""
    forward = pose.rotation[:, 0] if is_base_pose(pose) else pose.rotation[:, 2]
    return math.atan2(forward[1], forward[0]) if math.hypot(forward[0], forward[1]) > 1e-6 else 0.0


def transform_points(a_T_b: Pose, points: ArrayLike) -> NDArray[np.float64]:
    """Apply ``a_T_b`` to ``(..., 3)`` points given in frame b."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[-1] != 3:
        raise FormatError(f"points must have a trailing axis of 3, got shape {pts.shape}")
    r = a_T_b.rotation
    t = a_T_b.translation
    # Explicit multiply-adds: avoids a slow BLAS path for (N, 3) @ (3, 3) on some machines.
    x, y, z = pts[..., 0], pts[..., 1], pts[..., 2]
    return np.stack(
        [
            r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + t[0],
            r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + t[1],
            r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + t[2],
        ],
        axis=-1,
    )


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """Pinhole intrinsics in pixels; ``(cx, cy)`` is measured from the top-left pixel corner.

    >>> k = Intrinsics.from_hfov(320, 240, 90.0)
    >>> round(k.fx, 3), k.cx
    (160.0, 160.0)
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise FormatError(f"image size must be positive, got {self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0) or not all(math.isfinite(v) for v in (self.fx, self.fy, self.cx, self.cy)):
            raise FormatError(f"focal lengths must be positive and finite: fx={self.fx}, fy={self.fy}")

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_deg: float) -> Intrinsics:
        """Square pixels, principal point at the image centre, horizontal field of view."""
        if not 0.0 < hfov_deg < 180.0:
            raise FormatError(f"hfov_deg must be in (0, 180), got {hfov_deg}")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(f, f, width / 2.0, height / 2.0, int(width), int(height))

    @classmethod
    def from_matrix(cls, k: ArrayLike, width: int, height: int) -> Intrinsics:
        """From a 3×3 camera matrix (skew must be zero)."""
        m = np.asarray(k, dtype=np.float64)
        if m.shape != (3, 3):
            raise FormatError(f"a camera matrix is 3x3, got shape {m.shape}")
        if abs(m[0, 1]) > 1e-9:
            raise FormatError("camera matrices with skew are not supported")
        return cls(float(m[0, 0]), float(m[1, 1]), float(m[0, 2]), float(m[1, 2]), int(width), int(height))

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The 3×3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov_deg(self) -> float:
        """Horizontal field of view in degrees."""
        return math.degrees(2.0 * math.atan(self.width / (2.0 * self.fx)))

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view in degrees."""
        return math.degrees(2.0 * math.atan(self.height / (2.0 * self.fy)))

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The same camera at another resolution."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, width, height)

    def to_dict(self) -> dict[str, float | int]:
        """A JSON-ready dict: its :data:`IntrinsicsDocument`."""
        return record_document(self)


#: The file document of :class:`Intrinsics` (``{"fx", "fy", "cx", "cy", "width", "height"}``),
#: shared by saved graphs and recorded episodes: as a pydantic field it reads the object into an
#: ``Intrinsics`` (:class:`~obsgraph.core.documents.RecordDocument`); :meth:`Intrinsics.to_dict`
#: writes it.
IntrinsicsDocument: TypeAlias = Annotated[Intrinsics, RecordDocument()]


def backproject(depth: NDArray[np.floating], intrinsics: Intrinsics) -> NDArray[np.float32]:
    """Back-project a depth image to camera-frame points.

    Args:
        depth: ``(H, W)`` z-depth in metres; 0 or NaN marks invalid pixels.
        intrinsics: the camera, of size ``W × H``.

    Returns:
        ``(H, W, 3)`` float32 points in the OpenCV camera frame, taken at pixel centres
        (pixel ``(u, v)`` has its centre at ``(u + 0.5, v + 0.5)``). Invalid pixels are NaN.
    """
    d = np.asarray(depth, dtype=np.float32)
    if d.shape != (intrinsics.height, intrinsics.width):
        raise FormatError(f"depth shape {d.shape} does not match intrinsics {intrinsics.width}x{intrinsics.height}")
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan).astype(np.float32)
    u = (np.arange(intrinsics.width, dtype=np.float32) + 0.5 - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height, dtype=np.float32) + 0.5 - intrinsics.cy) / intrinsics.fy
    x = d * u[None, :]
    y = d * v[:, None]
    return np.stack([x, y, d], axis=-1)


def project(points_cam: ArrayLike, intrinsics: Intrinsics) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Project ``(..., 3)`` camera-frame points to pixel coordinates.

    Returns ``(uv, in_front)``: continuous pixel coordinates ``(..., 2)`` (pixel centres at
    ``+0.5``; the inverse of :func:`backproject`), and whether each point has positive depth.
    Points behind the camera get NaN coordinates.
    """
    p = np.asarray(points_cam, dtype=np.float64)
    z = p[..., 2]
    in_front = z > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(in_front, intrinsics.fx * p[..., 0] / z + intrinsics.cx, np.nan)
        v = np.where(in_front, intrinsics.fy * p[..., 1] / z + intrinsics.cy, np.nan)
    return np.stack([u, v], axis=-1), in_front
